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

#include "urgr/common/error.hpp"
#include "urgr/perception/model_manifest.hpp"
#include "urgr/perception/recognizer.hpp"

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
/// --hand-quick-read on|off: the manifest's quick read ahead of the hand stage (urgr_node's ~hand_quick_read).
/// The model flags every tool takes: --detector, --hqnet, --classifier, --hand-locator,
/// --hand-classifier, --pose, --hand-landmarks (each a file that must load; "" or none: the stage off) on top of --models DIR's
/// manifest (model_manifest.hpp), --hand-mirror-read and --hand-quick-read.
struct ModelFlags {
  urgr::ModelOverrides overrides;
  urgr::MirrorRead hand_mirror_read = urgr::MirrorRead::kAsModel;
  const char* tool;  // names the tool in the one-line refusal of a bad --hand-mirror-read

  explicit ModelFlags(const char* tool_name) : tool(tool_name) {}

  /// Takes the current flag when it is one of these (reading its value); false otherwise.
  template <typename ReadValue>
  bool take(const std::string& flag, ReadValue&& value) {
    if (flag == "--detector") {
      overrides.detector_model = value();
    } else if (flag == "--hqnet") {
      overrides.hqnet_model = value();
    } else if (flag == "--classifier") {
      overrides.classifier_model = value();
    } else if (flag == "--hand-locator") {
      overrides.hand_locator_model = value();
    } else if (flag == "--hand-classifier") {
      overrides.hand_classifier_model = value();
    } else if (flag == "--pose") {
      overrides.pose_model = value();
    } else if (flag == "--hand-landmarks") {
      overrides.hand_landmarks_model = value();
    } else if (flag == "--hand-quick-read") {
      const std::string name = value();
      if (name != "on" && name != "off") {
        std::cerr << tool << ": --hand-quick-read must be on or off, got \"" << name << "\"\n";
        std::exit(2);
      }
      overrides.hand_quick_read = name == "on";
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

  /// Sets config's models from models_dir's manifest and the flags, saying on stderr which file each
  /// stage runs. Throws urgr::Error for a bad manifest (a file named by a flag that cannot be loaded
  /// is the Recognizer's error, later).
  void apply(const std::string& models_dir, urgr::RecognizerConfig& config) const {
    config.hand_mirror_read = hand_mirror_read;
    const urgr::ModelSelection selection = urgr::selectModels(models_dir, overrides);
    selection.applyTo(config);
    for (const auto& note : selection.notes) std::cerr << tool << ": " << note << "\n";
  }
};

}  // namespace urgr::tools
