// The urgr dataset folder (shared with training/, see training/README.md): images plus labels.jsonl,
// one JSON object per line: {"image": "<relative path>", "gesture": "<name>", "distance_m": 12.3,
// "person_box": [x, y, w, h], "arm": "left"|"right"|null, "hr_image": "<path>", "camera": {...},
// "split": ..., ...free keys}. The C++ side reads it for urgr_eval and the bag converters, and writes
// it for the recorder and bag -> dataset, so that an interrupted writer never leaves a sample
// half-written: files are written under a temporary name and renamed, and a label line is appended
// (in one write) only after its image exists.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "urgr/perception/camera_model.hpp"
#include "urgr/common/gesture.hpp"

namespace urgr {

struct DatasetRecord {
  std::string image;                       // relative to the dataset folder
  Gesture gesture = Gesture::None;
  double distance_m = 0;                   // NaN when the label has none (null or absent)
  std::optional<cv::Rect2d> person_box;    // pixels in `image`
  std::string arm;                         // "left", "right", "" = unknown (null)
  std::string hr_image;                    // "" = no high-resolution pair
  std::optional<CameraIntrinsics> camera;  // from "camera": fx, fy, cx, cy, width, height
  std::string split;                       // "" when absent
  // Every key of the line as read, free keys included; toJson() writes the typed fields over it, so
  // a record read and written again keeps what this struct does not model.
  nlohmann::json extra = nlohmann::json::object();
  int line = 0;                            // line number in labels.jsonl (reading only)

  nlohmann::json toJson() const;
  /// Throws urgr::Error naming `origin` (file:line) and the bad key.
  static DatasetRecord fromJson(const nlohmann::json& object, const std::string& origin);
};

struct Dataset {
  std::string folder;
  std::vector<DatasetRecord> records;
  // Non-fatal findings, e.g. an unfinished last line left by a writer that was killed.
  std::vector<std::string> warnings;

  /// Reads folder/labels.jsonl (images are not opened). Throws urgr::Error naming the file and
  /// line of a bad record, or the missing file. An unparsable LAST line without a newline is the
  /// trace of an interrupted write: skipped with a warning, the samples before it stay readable.
  static Dataset read(const std::string& folder);

  /// Absolute-or-relative path of a record's image (folder / record.image).
  std::string pathOf(const std::string& relative) const;
};

/// Appends samples to a dataset folder (created when missing). An existing labels.jsonl is kept and
/// appended to; an unfinished last line (no newline) is cut off first.
class DatasetWriter {
 public:
  explicit DatasetWriter(const std::string& folder);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  /// Writes `image` to images/<name> (and `hr` to hr/<name> when not empty), then appends the
  /// record with its `image` / `hr_image` set to those paths. The file type follows the name's
  /// extension (use .png for lossless). Throws urgr::Error when <name> exists already (a sample is
  /// never overwritten) or a file cannot be written. Returns the record as written.
  DatasetRecord add(const std::string& name, const cv::Mat& image, DatasetRecord record, const cv::Mat& hr = cv::Mat());

  /// True when images/<name> exists (to pick a free name).
  bool exists(const std::string& name) const;
  const std::string& folder() const { return folder_; }

 private:
  std::string folder_;
  int labels_fd_ = -1;
};

/// Writes `content` to `path` through a temporary file in the same folder and a rename, so readers
/// see the old file or the whole new one. Throws urgr::Error naming the path.
void writeFileAtomically(const std::string& path, const std::string& content);

/// Encodes `image` by the extension of `path` and writes it atomically. Throws urgr::Error naming
/// the path when the image cannot be encoded or written.
void writeImageAtomically(const std::string& path, const cv::Mat& image);

}  // namespace urgr
