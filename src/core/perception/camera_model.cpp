#include "urgr/perception/camera_model.hpp"

#include <cmath>
#include <limits>

#include "urgr/common/error.hpp"

namespace urgr {

CameraIntrinsics CameraIntrinsics::fromFieldOfView(int width, int height, double hfov_rad) {
  if (width <= 0 || height <= 0) throw Error("camera size must be positive");
  if (!(hfov_rad > 0.0 && hfov_rad < M_PI)) {
    throw Error("horizontal field of view must be in (0, pi) rad, got " + std::to_string(hfov_rad));
  }
  CameraIntrinsics camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = 0.5 * width / std::tan(0.5 * hfov_rad);
  camera.cx = 0.5 * (width - 1);
  camera.cy = 0.5 * (height - 1);
  return camera;
}

CameraIntrinsics CameraIntrinsics::scaledTo(int new_width, int new_height) const {
  if (!valid()) throw Error("cannot scale invalid camera intrinsics");
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  CameraIntrinsics out = *this;
  out.width = new_width;
  out.height = new_height;
  out.fx *= sx;
  out.cx = (cx + 0.5) * sx - 0.5;
  out.fy *= sy;
  out.cy = (cy + 0.5) * sy - 0.5;
  return out;
}

UserPosition estimateUserPosition(const cv::Rect2f& box, const CameraIntrinsics& camera,
                                  double person_height_m) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!camera.valid() || !(box.height > 0) || !(person_height_m > 0)) {
    return {nan, nan, {nan, nan, nan}};
  }
  const double range = camera.fy * person_height_m / box.height;
  const double u = box.x + 0.5 * box.width;
  const double v = box.y + 0.5 * box.height;
  const double x = (u - camera.cx) / camera.fx * range;
  const double y = (v - camera.cy) / camera.fy * range;
  // Optical x points right; REP-103 body y points left, hence the sign.
  const double bearing = std::atan2(-x, range);
  const bool cut = box.y <= kFrameEdgeMarginPx || box.y + box.height >= camera.height - kFrameEdgeMarginPx;
  return {range, bearing, {x, y, range}, cut};
}

}  // namespace urgr
