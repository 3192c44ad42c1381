#include "urgr/common/image_file.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "urgr/common/error.hpp"

namespace urgr {

std::string jpegStructureProblem(std::string_view bytes) {
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(bytes[i]); };
  if (bytes.size() < 4 || byte(0) != 0xFF || byte(1) != 0xD8) return "not a JPEG (no start-of-image marker)";
  std::size_t i = 2;
  while (true) {
    // Fill bytes (0xFF repeated) may stand before a marker.
    while (i < bytes.size() && byte(i) == 0xFF && i + 1 < bytes.size() && byte(i + 1) == 0xFF) ++i;
    if (i + 1 >= bytes.size()) return "truncated JPEG: the file ends before its end-of-image marker";
    if (byte(i) != 0xFF) return "corrupt JPEG: expected a marker at byte " + std::to_string(i);
    const unsigned marker = byte(i + 1);
    i += 2;
    if (marker == 0xD9) return std::string();                  // end of image
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // no length field
    if (i + 2 > bytes.size()) return "truncated JPEG: the file ends inside a marker segment";
    const std::size_t length = (std::size_t(byte(i)) << 8) | byte(i + 1);
    if (length < 2) return "corrupt JPEG: a marker segment of length " + std::to_string(length);
    if (i + length > bytes.size()) return "truncated JPEG: the file ends inside a marker segment";
    i += length;
    if (marker != 0xDA) continue;
    // Start of scan: entropy-coded data up to the next marker that is neither a stuffed 0xFF00 nor a
    // restart marker.
    while (true) {
      while (i < bytes.size() && byte(i) != 0xFF) ++i;
      if (i + 1 >= bytes.size()) return "truncated JPEG: the file ends inside the image data";
      const unsigned next = byte(i + 1);
      if (next == 0x00 || (next >= 0xD0 && next <= 0xD7) || next == 0xFF) {
        i += next == 0xFF ? 1 : 2;
        continue;
      }
      break;
    }
  }
}

cv::Mat readImageFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(path + ": no such file");
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot be opened");
  const std::vector<uchar> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(path + ": read error");
  if (bytes.empty()) throw Error(path + ": empty file");
  if (bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8) {
    const std::string problem =
        jpegStructureProblem(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
    if (!problem.empty()) throw Error(path + ": " + problem);
  }
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
  if (image.empty()) throw Error(path + ": cannot decode the image (not an image format OpenCV reads, or corrupt)");
  return image;
}

}  // namespace urgr
