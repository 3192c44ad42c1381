// Reading node parameters so that a typo in YAML is an error at start, not a silent default.
#pragma once

#include <string>

#include <ros/node_handle.h>

#include "urgr/perception/camera_model.hpp"

namespace urgr_ros {

/// The value of private parameter `name`, or `fallback` when it is not set. Throws urgr::Error naming
/// the parameter when it is set with the wrong type (e.g. a string where a number belongs).
double param(const ros::NodeHandle& pnh, const std::string& name, double fallback);
int param(const ros::NodeHandle& pnh, const std::string& name, int fallback);
bool param(const ros::NodeHandle& pnh, const std::string& name, bool fallback);
std::string param(const ros::NodeHandle& pnh, const std::string& name, const std::string& fallback);
inline std::string param(const ros::NodeHandle& pnh, const std::string& name, const char* fallback) {
  return param(pnh, name, std::string(fallback));
}

/// Throws urgr::Error naming the parameter when `value` is outside [low, high].
void requireInRange(const ros::NodeHandle& pnh, const std::string& name, double value, double low, double high);

}  // namespace urgr_ros
