#include "urgr/data/dataset.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kLabelsFile = "labels.jsonl";

double numberAt(const json& object, const char* key, const std::string& where) {
  if (!object.contains(key) || !object[key].is_number()) {
    throw Error(where + ": \"" + key + "\" must be a number");
  }
  return object[key].get<double>();
}

std::string optionalString(const json& object, const char* key, const std::string& origin) {
  if (!object.contains(key) || object[key].is_null()) return "";
  if (!object[key].is_string()) throw Error(origin + ": \"" + key + "\" must be a string or null");
  return object[key].get<std::string>();
}

std::string systemError(const std::string& what, const std::string& path) {
  return what + " " + path + ": " + std::strerror(errno);
}

// Writes all of `data` with as few write() calls as the kernel allows (one for a label line).
void writeAll(int fd, const std::string& data, const std::string& path) {
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error(systemError("cannot write", path));
    }
    done += static_cast<std::size_t>(n);
  }
}

}  // namespace

json DatasetRecord::toJson() const {
  json out = extra.is_object() ? extra : json::object();
  out["image"] = image;
  out["gesture"] = std::string(gestureName(gesture));
  out["distance_m"] = std::isfinite(distance_m) ? json(distance_m) : json(nullptr);
  out["person_box"] = person_box ? json::array({person_box->x, person_box->y, person_box->width, person_box->height})
                                 : json(nullptr);
  out["arm"] = arm.empty() ? json(nullptr) : json(arm);
  if (hr_image.empty()) {
    out.erase("hr_image");
  } else {
    out["hr_image"] = hr_image;
  }
  if (camera) {
    json& c = out["camera"];
    if (!c.is_object()) c = json::object();
    c["fx"] = camera->fx;
    c["fy"] = camera->fy;
    c["cx"] = camera->cx;
    c["cy"] = camera->cy;
    c["width"] = camera->width;
    c["height"] = camera->height;
  }
  if (!split.empty()) out["split"] = split;
  return out;
}

DatasetRecord DatasetRecord::fromJson(const json& object, const std::string& origin) {
  if (!object.is_object()) throw Error(origin + ": a label line must be a JSON object");
  DatasetRecord r;
  r.extra = object;
  if (!object.contains("image") || !object["image"].is_string() || object["image"].get<std::string>().empty()) {
    throw Error(origin + ": \"image\" must be a non-empty path");
  }
  r.image = object["image"].get<std::string>();
  if (!object.contains("gesture") || !object["gesture"].is_string()) {
    throw Error(origin + ": \"gesture\" must be a gesture name");
  }
  const auto gesture = gestureFromName(object["gesture"].get<std::string>());
  if (!gesture) {
    throw Error(origin + ": unknown gesture \"" + object["gesture"].get<std::string>() +
                "\" (" + gestureNameList() + ")");
  }
  r.gesture = *gesture;
  r.distance_m = std::numeric_limits<double>::quiet_NaN();
  if (object.contains("distance_m") && !object["distance_m"].is_null()) {
    r.distance_m = numberAt(object, "distance_m", origin);
    if (!std::isfinite(r.distance_m) || r.distance_m < 0) {
      throw Error(origin + ": \"distance_m\" must be >= 0 metres or null");
    }
  }
  if (object.contains("person_box") && !object["person_box"].is_null()) {
    const json& box = object["person_box"];
    if (!box.is_array() || box.size() != 4 || !box[0].is_number() || !box[1].is_number() || !box[2].is_number() ||
        !box[3].is_number() || box[2].get<double>() <= 0 || box[3].get<double>() <= 0) {
      throw Error(origin + ": \"person_box\" must be [x, y, w, h] with w, h > 0, got " + box.dump());
    }
    r.person_box = cv::Rect2d(box[0].get<double>(), box[1].get<double>(), box[2].get<double>(), box[3].get<double>());
  }
  r.arm = optionalString(object, "arm", origin);
  if (!r.arm.empty() && r.arm != "left" && r.arm != "right") {
    throw Error(origin + ": \"arm\" must be \"left\", \"right\" or null, got \"" + r.arm + "\"");
  }
  r.hr_image = optionalString(object, "hr_image", origin);
  r.split = optionalString(object, "split", origin);
  if (object.contains("camera") && !object["camera"].is_null()) {
    const json& c = object["camera"];
    const std::string where = origin + ": camera";
    if (!c.is_object()) throw Error(where + " must be an object");
    CameraIntrinsics camera;
    camera.fx = numberAt(c, "fx", where);
    camera.fy = numberAt(c, "fy", where);
    camera.cx = numberAt(c, "cx", where);
    camera.cy = numberAt(c, "cy", where);
    camera.width = static_cast<int>(numberAt(c, "width", where));
    camera.height = static_cast<int>(numberAt(c, "height", where));
    if (!camera.valid()) throw Error(where + ": needs fx, fy, width, height > 0");
    r.camera = camera;
  }
  return r;
}

Dataset Dataset::read(const std::string& folder) {
  const std::string path = (fs::path(folder) / kLabelsFile).string();
  if (!fs::is_directory(folder)) throw Error("dataset " + folder + ": no such folder");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("dataset " + folder + ": no labels file " + path);
  std::stringstream whole;
  whole << in.rdbuf();
  const std::string text = whole.str();

  Dataset dataset;
  dataset.folder = folder;
  std::size_t start = 0;
  int line_no = 0;
  while (start < text.size()) {
    ++line_no;
    const std::size_t end = text.find('\n', start);
    const bool terminated = end != std::string::npos;
    const std::string line = text.substr(start, (terminated ? end : text.size()) - start);
    start = terminated ? end + 1 : text.size();
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string origin = path + ":" + std::to_string(line_no);
    json object;
    try {
      object = json::parse(line);
    } catch (const json::exception& e) {
      if (!terminated) {
        dataset.warnings.push_back(origin + ": unfinished last line (interrupted write?) skipped");
        break;
      }
      throw Error(origin + ": not JSON (" + e.what() + ")");
    }
    DatasetRecord record = DatasetRecord::fromJson(object, origin);
    record.line = line_no;
    dataset.records.push_back(std::move(record));
  }
  return dataset;
}

std::string Dataset::pathOf(const std::string& relative) const { return (fs::path(folder) / relative).string(); }

void writeFileAtomically(const std::string& path, const std::string& content) {
  const std::string temporary = path + ".tmp" + std::to_string(::getpid());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(systemError("cannot create", temporary));
  try {
    writeAll(fd, content, temporary);
  } catch (...) {
    ::close(fd);
    ::unlink(temporary.c_str());
    throw;
  }
  if (::close(fd) != 0 || ::rename(temporary.c_str(), path.c_str()) != 0) {
    const std::string message = systemError("cannot write", path);
    ::unlink(temporary.c_str());
    throw Error(message);
  }
}

void writeImageAtomically(const std::string& path, const cv::Mat& image) {
  if (image.empty()) throw Error("image " + path + ": nothing to write (empty image)");
  std::vector<uchar> bytes;
  bool encoded = false;
  try {
    encoded = cv::imencode(fs::path(path).extension().string(), image, bytes);
  } catch (const cv::Exception& e) {
    throw Error("image " + path + ": cannot encode (" + e.what() + ")");
  }
  if (!encoded) throw Error("image " + path + ": cannot encode as " + fs::path(path).extension().string());
  writeFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

DatasetWriter::DatasetWriter(const std::string& folder) : folder_(folder) {
  std::error_code error;
  fs::create_directories(fs::path(folder) / "images", error);
  if (error) throw Error("dataset " + folder + ": cannot create images/ (" + error.message() + ")");
  const std::string path = (fs::path(folder) / kLabelsFile).string();
  labels_fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (labels_fd_ < 0) throw Error(systemError("cannot open", path));
  // A writer killed mid-line left a tail without newline: cut it so the next line starts clean.
  struct stat info {};
  if (::fstat(labels_fd_, &info) == 0 && info.st_size > 0) {
    std::ifstream in(path, std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!text.empty() && text.back() != '\n') {
      const std::size_t keep = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
      if (::ftruncate(labels_fd_, static_cast<off_t>(keep)) != 0) {
        const std::string message = systemError("cannot cut the unfinished last line of", path);
        ::close(labels_fd_);
        throw Error(message);
      }
    }
  }
}

DatasetWriter::~DatasetWriter() {
  if (labels_fd_ >= 0) ::close(labels_fd_);
}

bool DatasetWriter::exists(const std::string& name) const { return fs::exists(fs::path(folder_) / "images" / name); }

DatasetRecord DatasetWriter::add(const std::string& name, const cv::Mat& image, DatasetRecord record, const cv::Mat& hr) {
  if (name.empty() || name.find('/') != std::string::npos) {
    throw Error("dataset " + folder_ + ": sample name \"" + name + "\" must be a plain file name");
  }
  if (exists(name)) throw Error("dataset " + folder_ + ": images/" + name + " exists already (never overwritten)");
  record.image = "images/" + name;
  writeImageAtomically((fs::path(folder_) / record.image).string(), image);
  record.hr_image.clear();
  if (!hr.empty()) {
    std::error_code error;
    fs::create_directories(fs::path(folder_) / "hr", error);
    if (error) throw Error("dataset " + folder_ + ": cannot create hr/ (" + error.message() + ")");
    record.hr_image = "hr/" + name;
    writeImageAtomically((fs::path(folder_) / record.hr_image).string(), hr);
  }
  record.extra.erase("_line");
  writeAll(labels_fd_, record.toJson().dump() + "\n", (fs::path(folder_) / kLabelsFile).string());
  return record;
}

}  // namespace urgr
