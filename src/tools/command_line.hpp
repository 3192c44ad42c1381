// Command-line reading shared by the urgr tools. A bad flag or value ends the tool with exit status 2
// and one line naming the tool, the flag and what was wrong; nothing throws past main() (std::stoi
// used to abort a tool with "terminate called" on `--frames abc`).
#pragma once

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <string>

#include "urgr/error.hpp"
#include "urgr/recognizer.hpp"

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

  /// The word after the current flag as a user policy name (urgr_node's ~user_policy).
  UserPolicy userPolicy() {
    const std::string text = value();
    try {
      return userPolicyFromName(text);
    } catch (const Error&) {
      fail(arg_ + " must be highest_score, largest_box or gesturing, got \"" + text + "\"");
    }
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

/// --classifier F, --hand-locator F, --hand-classifier F: the two kinds of gesture classifier;
/// --hand-mirror-read model|on|off: how the hand stage reads its locator (urgr_node's ~hand_mirror_read).
struct ClassifierFlags {
  std::optional<std::string> classifier, hand_locator, hand_classifier;
  urgr::MirrorRead hand_mirror_read = urgr::MirrorRead::kAsModel;
  const char* tool;  // names the tool in the one-line refusal of a bad --hand-mirror-read

  explicit ClassifierFlags(const char* tool_name) : tool(tool_name) {}

  /// Takes the current flag when it is one of the three (reading its value); false otherwise.
  template <typename ReadValue>
  bool take(const std::string& flag, ReadValue&& value) {
    if (flag == "--classifier") {
      classifier = value();
    } else if (flag == "--hand-locator") {
      hand_locator = value();
    } else if (flag == "--hand-classifier") {
      hand_classifier = value();
    } else if (flag == "--hand-mirror-read") {
      const std::string name = value();
      try {
        hand_mirror_read = urgr::mirrorReadFromName(name);
      } catch (const urgr::Error&) {
        std::cerr << tool << ": --hand-mirror-read must be model, on or off, got \"" << name << "\"\n";
        std::exit(2);
      }
    } else {
      return false;
    }
    return true;
  }

  /// Sets config's classifier models. Files named by a flag must load (a hand model named alone, or
  /// with --classifier, is the Recognizer's error). Without flags: models_dir's gvit.onnx, else its
  /// hand_locator.onnx + hand_classifier.onnx when it holds both, else none (said on stderr).
  void apply(const char* tool, const std::string& models_dir, urgr::RecognizerConfig& config) const {
    config.hand_mirror_read = hand_mirror_read;
    if (classifier || hand_locator || hand_classifier) {
      config.classifier_model = classifier.value_or("");
      config.hand_locator_model = hand_locator.value_or("");
      config.hand_classifier_model = hand_classifier.value_or("");
      return;
    }
    namespace fs = std::filesystem;
    const fs::path gvit = fs::path(models_dir) / "gvit.onnx";
    const fs::path locator = fs::path(models_dir) / "hand_locator.onnx";
    const fs::path hand = fs::path(models_dir) / "hand_classifier.onnx";
    const bool hand_stage = fs::exists(locator) && fs::exists(hand);
    if (fs::exists(gvit)) {
      config.classifier_model = gvit.string();
      if (hand_stage) std::cerr << tool << ": " << models_dir << " also has the hand stage; --hand-locator/--hand-classifier pick it\n";
    } else if (hand_stage) {
      config.hand_locator_model = locator.string();
      config.hand_classifier_model = hand.string();
    } else {
      std::cerr << tool << ": no " << gvit.string() << " (nor hand_locator.onnx + hand_classifier.onnx): gesture classification off\n";
    }
  }
};

}  // namespace urgr::tools
