// Command-line reading shared by the urgr tools. A bad flag or value ends the tool with exit status 2
// and one line naming the tool, the flag and what was wrong; nothing throws past main() (std::stoi
// used to abort a tool with "terminate called" on `--frames abc`).
#pragma once

#include <cerrno>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <string>

namespace urgr::tools {

class CommandLine {
 public:
  /// `usage` prints the tool's help; it is shown after every error.
  CommandLine(const char* tool, int argc, char** argv, void (*usage)(std::ostream&))
      : tool_(tool), argc_(argc), argv_(argv), usage_(usage) {}

  /// Moves to the next argument; false when there are none left.
  bool next() {
    if (index_ + 1 >= argc_) return false;
    arg_ = argv_[++index_];
    return true;
  }
  const std::string& arg() const { return arg_; }
  bool isFlag() const { return arg_.size() > 1 && arg_[0] == '-'; }

  /// The word after the current flag.
  std::string value() {
    if (index_ + 1 >= argc_) fail(arg_ + " needs a value");
    return argv_[++index_];
  }

  /// The word after the current flag as a number in [low, high].
  double number(double low, double high) {
    const std::string text = value();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || errno == ERANGE || !(v >= low && v <= high)) {
      fail(arg_ + " must be a number in [" + shortNumber(low) + ", " + shortNumber(high) + "], got \"" + text + "\"");
    }
    return v;
  }

  /// The word after the current flag as a whole number in [low, high].
  int integer(int low, int high) {
    const std::string text = value();
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || errno == ERANGE || v < low || v > high) {
      fail(arg_ + " must be a whole number in [" + std::to_string(low) + ", " + std::to_string(high) + "], got \"" +
           text + "\"");
    }
    return static_cast<int>(v);
  }

  [[noreturn]] void unknown() const { fail("unknown option " + arg_); }

  [[noreturn]] void fail(const std::string& message) const {
    std::cerr << tool_ << ": " << message << "\n";
    if (usage_ != nullptr) usage_(std::cerr);
    std::exit(2);
  }

 private:
  static std::string shortNumber(double v) {
    std::string s = std::to_string(v);
    s.erase(s.find_last_not_of('0') + 1);
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s;
  }

  const char* tool_;
  int argc_;
  char** argv_;
  void (*usage_)(std::ostream&);
  int index_ = 0;
  std::string arg_;
};

}  // namespace urgr::tools
