// A name -> factory table for the places where the product grows: person-detector decoders by their
// sidecar's output kind, gesture models by their crop model's kind, robot adapters by name. Entries
// register from their own files (at static initialisation, or at start-up); a Registry is built on
// first use inside a function, so the order in which files register does not matter.
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "urgr/common/error.hpp"

namespace urgr {

template <typename Factory>
class Registry {
 public:
  /// `what` names an entry in errors ("detector decoder", "gesture model", ...).
  explicit Registry(std::string what) : what_(std::move(what)) {}

  /// Adds `factory` under `name`. Throws urgr::Error for an empty name, an empty factory or a name
  /// registered twice.
  void add(const std::string& name, Factory factory) {
    if (name.empty()) throw Error(what_ + " registry: an entry needs a name");
    if (!factory) throw Error(what_ + " \"" + name + "\": registered without a factory");
    std::lock_guard<std::mutex> lock(mutex_);
    if (!factories_.emplace(name, std::move(factory)).second) {
      throw Error(what_ + " \"" + name + "\" is registered twice");
    }
  }

  /// The factory registered under `name`; an empty Factory when there is none.
  Factory find(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto found = factories_.find(name);
    return found == factories_.end() ? Factory() : found->second;
  }

  bool contains(const std::string& name) const { return static_cast<bool>(find(name)); }

  /// The registered names, sorted.
  std::vector<std::string> names() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> out;
    for (const auto& entry : factories_) out.push_back(entry.first);
    return out;
  }

  /// The names for messages: "a, b, c", or "none".
  std::string namesText() const {
    std::string out;
    for (const std::string& name : names()) out += (out.empty() ? "" : ", ") + name;
    return out.empty() ? "none" : out;
  }

 private:
  std::string what_;
  mutable std::mutex mutex_;
  std::map<std::string, Factory> factories_;
};

}  // namespace urgr
