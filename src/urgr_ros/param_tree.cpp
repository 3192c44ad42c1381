#include "urgr_ros/param_tree.hpp"

#include <ros/param.h>
#include <XmlRpcValue.h>

namespace urgr_ros {
namespace {

YAML::Node toYaml(XmlRpc::XmlRpcValue& value) {
  switch (value.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return YAML::Node(static_cast<bool>(value));
    case XmlRpc::XmlRpcValue::TypeInt:
      return YAML::Node(static_cast<int>(value));
    case XmlRpc::XmlRpcValue::TypeDouble:
      return YAML::Node(static_cast<double>(value));
    case XmlRpc::XmlRpcValue::TypeString:
      return YAML::Node(static_cast<std::string>(value));
    case XmlRpc::XmlRpcValue::TypeArray: {
      YAML::Node out(YAML::NodeType::Sequence);
      for (int i = 0; i < value.size(); ++i) out.push_back(toYaml(value[i]));
      return out;
    }
    case XmlRpc::XmlRpcValue::TypeStruct: {
      YAML::Node out(YAML::NodeType::Map);
      for (auto& item : value) out[item.first] = toYaml(item.second);
      return out;
    }
    default:
      // A date or binary value is no behaviour parameter: hand its text to the parser, which names it.
      return YAML::Node(value.toXml());
  }
}

}  // namespace

YAML::Node paramTree(const std::string& ns, const std::set<std::string>& skip) {
  XmlRpc::XmlRpcValue value;
  YAML::Node out(YAML::NodeType::Map);
  if (!ros::param::get(ns, value) || value.getType() != XmlRpc::XmlRpcValue::TypeStruct) return out;
  for (auto& item : value) {
    if (skip.count(item.first) == 0) out[item.first] = toYaml(item.second);
  }
  return out;
}

YAML::Node overlayTree(const YAML::Node& base, const YAML::Node& overlay) {
  if (!base.IsMap() || !overlay.IsMap()) return YAML::Clone(overlay);
  YAML::Node out = YAML::Clone(base);
  for (const auto& item : overlay) {
    const std::string key = item.first.Scalar();
    out[key] = out[key] ? overlayTree(out[key], item.second) : YAML::Clone(item.second);
  }
  return out;
}

}  // namespace urgr_ros
