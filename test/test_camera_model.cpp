#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "urgr/perception/camera_model.hpp"
#include "urgr/common/error.hpp"

namespace {

TEST(CameraModel, FieldOfViewGivesTheFocalLength) {
  const auto c = urgr::CameraIntrinsics::fromFieldOfView(640, 480, M_PI / 2);  // 90 deg
  EXPECT_NEAR(c.fx, 320.0, 1e-9);
  EXPECT_NEAR(c.fy, 320.0, 1e-9);
  EXPECT_NEAR(c.cx, 319.5, 1e-9);
  EXPECT_THROW(urgr::CameraIntrinsics::fromFieldOfView(640, 480, 0), urgr::Error);
  EXPECT_THROW(urgr::CameraIntrinsics::fromFieldOfView(0, 480, 1.0), urgr::Error);
}

TEST(CameraModel, RangeFromBoxHeight) {
  urgr::CameraIntrinsics c{500, 500, 319.5, 239.5, 640, 480};
  // 1.7 m person 34 px tall at f = 500 px -> 25 m.
  const auto p = urgr::estimateUserPosition(cv::Rect2f(302.5f, 222.5f, 34, 34), c, 1.7);
  EXPECT_NEAR(p.range_m, 25.0, 1e-9);
  EXPECT_NEAR(p.bearing_rad, 0.0, 1e-9);
}

TEST(CameraModel, BearingIsPositiveToTheCamerasLeft) {
  urgr::CameraIntrinsics c{500, 500, 319.5, 239.5, 640, 480};
  const auto left = urgr::estimateUserPosition(cv::Rect2f(0, 200, 40, 100), c, 1.7);
  const auto right = urgr::estimateUserPosition(cv::Rect2f(600, 200, 40, 100), c, 1.7);
  EXPECT_GT(left.bearing_rad, 0);
  EXPECT_LT(right.bearing_rad, 0);
  EXPECT_NEAR(left.bearing_rad, std::atan((319.5 - 20) / 500), 1e-9);
  EXPECT_LT(left.optical.x, 0);  // optical x points right
}

// A standing 1.7 m person seen by a level camera 0.4 m above the ground (a Go1's head camera): the
// box from the feet to the head, clipped to the image as a detector's is.
cv::Rect2f standingPersonBox(const urgr::CameraIntrinsics& c, double distance_m) {
  const double camera_height_m = 0.4, person_height_m = 1.7;
  const double head_row = c.cy - c.fy * (person_height_m - camera_height_m) / distance_m;
  const double feet_row = c.cy + c.fy * camera_height_m / distance_m;
  const double top = std::max(0.0, head_row), bottom = std::min(static_cast<double>(c.height), feet_row);
  return cv::Rect2f(300.0f, static_cast<float>(top), 40.0f, static_cast<float>(bottom - top));
}

TEST(CameraModel, ABoxCutByTheTopOrBottomEdgeGivesOnlyAnUpperBound) {
  const auto c = urgr::CameraIntrinsics::fromFieldOfView(640, 480, 68.0 * M_PI / 180);
  // Whole in view: the range is the distance, and it is not flagged.
  const auto far = urgr::estimateUserPosition(standingPersonBox(c, 5.0), c, 1.7);
  EXPECT_NEAR(far.range_m, 5.0, 1e-6);
  EXPECT_FALSE(far.range_is_upper_bound);
  // Nearer than ~2.5 m the head leaves the image: the box shrinks against the person, so the range
  // from its height reads farther than the person is (at 1.5 m about 2.3 m, past a 2 m standoff).
  for (const double distance : {2.0, 1.5, 1.0}) {
    const auto near = urgr::estimateUserPosition(standingPersonBox(c, distance), c, 1.7);
    EXPECT_TRUE(near.range_is_upper_bound) << distance;
    EXPECT_GT(near.range_m, distance + 0.3) << distance;
  }
  // Cut at the bottom only (feet below the image) counts too; the sides do not.
  EXPECT_TRUE(urgr::estimateUserPosition(cv::Rect2f(300, 200, 40, 279.5f), c, 1.7).range_is_upper_bound);
  EXPECT_FALSE(urgr::estimateUserPosition(cv::Rect2f(0, 200, 40, 100), c, 1.7).range_is_upper_bound);
  EXPECT_FALSE(urgr::estimateUserPosition(cv::Rect2f(600, 200, 40, 100), c, 1.7).range_is_upper_bound);
  EXPECT_FALSE(urgr::estimateUserPosition(cv::Rect2f(300, 1.5f, 40, 100), c, 1.7).range_is_upper_bound);
}

TEST(CameraModel, UnknownCameraGivesNaN) {
  const auto p = urgr::estimateUserPosition(cv::Rect2f(0, 0, 10, 10), urgr::CameraIntrinsics{}, 1.7);
  EXPECT_TRUE(std::isnan(p.range_m));
  EXPECT_TRUE(std::isnan(p.bearing_rad));
}

TEST(CameraModel, ScalingFollowsTheImage) {
  urgr::CameraIntrinsics c{500, 500, 319.5, 239.5, 640, 480};
  const auto half = c.scaledTo(320, 240);
  EXPECT_NEAR(half.fx, 250, 1e-9);
  EXPECT_NEAR(half.cx, 159.5, 1e-9);
  // Same person, half the pixels: same range.
  EXPECT_NEAR(urgr::estimateUserPosition(cv::Rect2f(0, 0, 17, 17), half, 1.7).range_m, 25.0, 1e-9);
}

}  // namespace
