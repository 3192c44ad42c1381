// sensor_msgs/CameraInfo <-> urgr::CameraIntrinsics, in one place for the nodes and the bag tools.
// urgr's range and bearing use the pinhole part only (K's fx, fy, cx, cy): the user sits near the
// image centre at range, where lens distortion is small next to the person-height prior's error.
#pragma once

#include <sensor_msgs/CameraInfo.h>

#include "urgr/perception/camera_model.hpp"

namespace urgr_ros {

/// The pinhole intrinsics of `info`; check valid(): an uncalibrated camera_info has a zero K.
inline urgr::CameraIntrinsics intrinsicsFromCameraInfo(const sensor_msgs::CameraInfo& info) {
  urgr::CameraIntrinsics camera;
  camera.fx = info.K[0];
  camera.fy = info.K[4];
  camera.cx = info.K[2];
  camera.cy = info.K[5];
  camera.width = static_cast<int>(info.width);
  camera.height = static_cast<int>(info.height);
  return camera;
}

/// A distortion-free camera_info (plumb_bob, D = 0, R = I) for `camera`; the header is the caller's.
inline sensor_msgs::CameraInfo cameraInfoFromIntrinsics(const urgr::CameraIntrinsics& camera) {
  sensor_msgs::CameraInfo info;
  info.width = static_cast<uint32_t>(camera.width);
  info.height = static_cast<uint32_t>(camera.height);
  info.distortion_model = "plumb_bob";
  info.D.assign(5, 0.0);
  info.K = {camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {camera.fx, 0, camera.cx, 0, 0, camera.fy, camera.cy, 0, 0, 0, 1, 0};
  return info;
}

}  // namespace urgr_ros
