// One line for whatever a pipeline stage threw, for the error field of that frame's result.
#pragma once

#include <exception>
#include <string>

namespace urgr {

/// The message of `failure`: urgr::Error and any std::exception by what(), cv::Exception by its msg
/// ("OpenCV: ..."), anything else as "unknown exception".
std::string exceptionText(std::exception_ptr failure);

}  // namespace urgr
