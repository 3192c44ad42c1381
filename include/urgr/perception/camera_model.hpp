// Where the user is, from a person box and the camera intrinsics (pinhole, no distortion: at 25 m
// the user spans a few dozen pixels near the image centre, where distortion is negligible next to
// the height prior's own error).
#pragma once

#include <limits>

#include <opencv2/core.hpp>

namespace urgr {

struct CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;

  bool valid() const { return fx > 0 && fy > 0 && width > 0 && height > 0; }

  /// A pinhole camera of `width` x `height` pixels with horizontal field of view `hfov_rad` and
  /// square pixels, centred: what a webcam without calibration is assumed to be.
  static CameraIntrinsics fromFieldOfView(int width, int height, double hfov_rad);

  /// The same camera for an image scaled to `width` x `height` (camera_info may describe a
  /// different resolution than the frames that arrive).
  CameraIntrinsics scaledTo(int width, int height) const;
};

struct UserPosition {
  double range_m = std::numeric_limits<double>::quiet_NaN();      // along the optical axis (z); NaN when unknown
  double bearing_rad = std::numeric_limits<double>::quiet_NaN();  // REP-103: positive = to the camera's left; NaN when unknown
  cv::Point3d optical;  // the user's centre in the camera optical frame (x right, y down, z forward)
  // The box reaches the image's top or bottom edge, so part of the user's height is out of view and
  // they are nearer than range_m (by how much is not known). A low head camera cuts a standing
  // person's head off from ~2.5 m in, where the range from the box height stops falling.
  bool range_is_upper_bound = false;
};

/// Pixels from the image's top or bottom edge within which a box counts as cut by it.
constexpr double kFrameEdgeMarginPx = 1.0;

/// Range from the box height and an assumed person height (the paper's users stand; a sitting or
/// partly hidden user reads farther than they are). Bearing from the box centre column. The box is
/// in the pixels of an image of camera.width x camera.height (range_is_upper_bound is read against
/// that image's top and bottom edges).
UserPosition estimateUserPosition(const cv::Rect2f& box, const CameraIntrinsics& camera,
                                  double person_height_m);

}  // namespace urgr
