#include "urgr_ros/ros_params.hpp"

#include <sstream>

#include <XmlRpcValue.h>

#include "urgr/common/error.hpp"

namespace urgr_ros {
namespace {

[[noreturn]] void wrongType(const ros::NodeHandle& pnh, const std::string& name, const char* wanted,
                            XmlRpc::XmlRpcValue& value) {
  throw urgr::Error("parameter " + pnh.resolveName(name) + " must be " + wanted + ", got " + value.toXml());
}

bool fetch(const ros::NodeHandle& pnh, const std::string& name, XmlRpc::XmlRpcValue& value) {
  return pnh.hasParam(name) && pnh.getParam(name, value);
}

}  // namespace

double param(const ros::NodeHandle& pnh, const std::string& name, double fallback) {
  XmlRpc::XmlRpcValue value;
  if (!fetch(pnh, name, value)) return fallback;
  if (value.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(value);
  if (value.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(value);
  wrongType(pnh, name, "a number", value);
}

int param(const ros::NodeHandle& pnh, const std::string& name, int fallback) {
  XmlRpc::XmlRpcValue value;
  if (!fetch(pnh, name, value)) return fallback;
  if (value.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(value);
  wrongType(pnh, name, "an integer", value);
}

bool param(const ros::NodeHandle& pnh, const std::string& name, bool fallback) {
  XmlRpc::XmlRpcValue value;
  if (!fetch(pnh, name, value)) return fallback;
  if (value.getType() == XmlRpc::XmlRpcValue::TypeBoolean) return static_cast<bool>(value);
  wrongType(pnh, name, "true or false", value);
}

std::string param(const ros::NodeHandle& pnh, const std::string& name, const std::string& fallback) {
  XmlRpc::XmlRpcValue value;
  if (!fetch(pnh, name, value)) return fallback;
  if (value.getType() == XmlRpc::XmlRpcValue::TypeString) return static_cast<std::string>(value);
  wrongType(pnh, name, "a string", value);
}

void requireInRange(const ros::NodeHandle& pnh, const std::string& name, double value, double low, double high) {
  if (!(value >= low && value <= high)) {
    std::ostringstream msg;
    msg << "parameter " << pnh.resolveName(name) << " must be in [" << low << ", " << high << "], got " << value;
    throw urgr::Error(msg.str());
  }
}

}  // namespace urgr_ros
