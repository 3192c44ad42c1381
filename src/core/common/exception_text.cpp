#include "urgr/common/exception_text.hpp"

#include <utility>

#include <opencv2/core.hpp>

namespace urgr {

std::string exceptionText(std::exception_ptr failure) {
  try {
    std::rethrow_exception(std::move(failure));
  } catch (const cv::Exception& e) {
    return "OpenCV: " + e.msg;
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "unknown exception";
  }
}

}  // namespace urgr
