// A namespace of the parameter server as a YAML tree, so that a node reads its parameters with the
// core's YAML parser (the same keys, defaults and checks as a YAML file) and `rosparam get` shows them.
#pragma once

#include <set>
#include <string>

#include <yaml-cpp/yaml.h>

namespace urgr_ros {

/// Every parameter under namespace `ns` (what `rosparam get ns` prints) as a YAML mapping, without the
/// top-level keys in `skip`; an empty mapping when none is set.
YAML::Node paramTree(const std::string& ns, const std::set<std::string>& skip = {});

/// `base` with every leaf of `overlay` put over it (mappings merged key by key, anything else replaced).
YAML::Node overlayTree(const YAML::Node& base, const YAML::Node& overlay);

}  // namespace urgr_ros
