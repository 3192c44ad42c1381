// Reading a still image so that a damaged file is an error, not a silently grey half-picture:
// OpenCV decodes a truncated JPEG with only a libjpeg warning on stderr.
#pragma once

#include <string>
#include <string_view>

#include <opencv2/core.hpp>

namespace urgr {

/// Empty when `bytes` hold a whole JPEG (every marker segment and scan up to the end-of-image
/// marker), else what is wrong. Data after the end of the image (a camera's trailer) is allowed.
std::string jpegStructureProblem(std::string_view bytes);

/// Reads and decodes `path` as an 8-bit BGR image. Throws urgr::Error naming the file when it is not
/// a regular file, cannot be read, is a truncated or corrupt JPEG, or does not decode.
cv::Mat readImageFile(const std::string& path);

}  // namespace urgr
