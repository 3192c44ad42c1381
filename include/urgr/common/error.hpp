// The one exception type of the core library. Messages name the file, parameter or value at fault,
// so that a user reading a log line knows what to fix without a debugger.
#pragma once

#include <stdexcept>
#include <string>

namespace urgr {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace urgr
