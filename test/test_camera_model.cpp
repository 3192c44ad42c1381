#include <cmath>

#include <gtest/gtest.h>

#include "urgr/camera_model.hpp"
#include "urgr/error.hpp"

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
