#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "urgr/perception/crop.hpp"
#include "urgr/common/error.hpp"

namespace {

const cv::Size kFrame(640, 480);

TEST(CropRule, GrowsTheBoxByDiagonalOverAOnEverySide) {
  // 30x40 box: diagonal 50, a = 5 -> margin exactly 10 px.
  const cv::Rect region = urgr::cropRegion(cv::Rect2f(100, 100, 30, 40), kFrame, 5.0);
  EXPECT_EQ(region, cv::Rect(90, 90, 50, 60));
}

TEST(CropRule, DefaultRatioIsThePapers) {
  EXPECT_DOUBLE_EQ(urgr::kDefaultCropRatio, 6.5);
  // 60x80 box: diagonal 100, margin 100/6.5 = 15.38 -> rounded outward to whole pixels.
  const cv::Rect region = urgr::cropRegion(cv::Rect2f(200, 200, 60, 80), kFrame);
  EXPECT_EQ(region.x, static_cast<int>(std::floor(200 - 100 / 6.5)));
  EXPECT_EQ(region.y, static_cast<int>(std::floor(200 - 100 / 6.5)));
  EXPECT_EQ(region.br().x, static_cast<int>(std::ceil(260 + 100 / 6.5)));
  EXPECT_EQ(region.br().y, static_cast<int>(std::ceil(280 + 100 / 6.5)));
}

TEST(CropRule, FractionalBoxesRoundOutward) {
  const cv::Rect region = urgr::cropRegion(cv::Rect2f(10.6f, 20.2f, 3.0f, 4.0f), kFrame, 5.0);  // margin 1
  EXPECT_EQ(region, cv::Rect(9, 19, 6, 7));
}

TEST(CropRule, ClampsAtEveryFrameEdge) {
  EXPECT_EQ(urgr::cropRegion(cv::Rect2f(0, 0, 30, 40), kFrame, 5.0), cv::Rect(0, 0, 40, 50));
  EXPECT_EQ(urgr::cropRegion(cv::Rect2f(610, 440, 30, 40), kFrame, 5.0), cv::Rect(600, 430, 40, 50));
  // A box larger than the frame becomes the whole frame.
  EXPECT_EQ(urgr::cropRegion(cv::Rect2f(-50, -50, 800, 600), kFrame, 6.5), cv::Rect(0, 0, 640, 480));
}

TEST(CropRule, BoxPartlyOutsideIsClampedAndBoxFullyOutsideIsEmpty) {
  EXPECT_EQ(urgr::cropRegion(cv::Rect2f(-20, 100, 30, 40), kFrame, 5.0), cv::Rect(0, 90, 20, 60));
  EXPECT_TRUE(urgr::cropRegion(cv::Rect2f(700, 100, 30, 40), kFrame, 5.0).empty());
  EXPECT_TRUE(urgr::cropRegion(cv::Rect2f(100, -200, 30, 40), kFrame, 5.0).empty());
}

TEST(CropRule, ZeroSizeBoxGivesOnlyItsPixel) {
  // Diagonal 0 -> no margin; the point still owns the pixel it falls in.
  EXPECT_EQ(urgr::cropRegion(cv::Rect2f(50.5f, 60.5f, 0, 0), kFrame, 6.5), cv::Rect(50, 60, 1, 1));
}

TEST(CropRule, RejectsBadRatioAndBadBoxes) {
  EXPECT_THROW(urgr::cropRegion(cv::Rect2f(0, 0, 10, 10), kFrame, 0.0), urgr::Error);
  EXPECT_THROW(urgr::cropRegion(cv::Rect2f(0, 0, 10, 10), kFrame, -1.0), urgr::Error);
  EXPECT_THROW(urgr::cropRegion(cv::Rect2f(0, 0, 10, 10), kFrame, NAN), urgr::Error);
  EXPECT_THROW(urgr::cropRegion(cv::Rect2f(0, 0, -1, 10), kFrame, 6.5), urgr::Error);
  EXPECT_THROW(urgr::cropRegion(cv::Rect2f(NAN, 0, 10, 10), kFrame, 6.5), urgr::Error);
  EXPECT_THROW(urgr::cropRegion(cv::Rect2f(0, 0, INFINITY, 10), kFrame, 6.5), urgr::Error);
}

TEST(CropUser, StretchesTheRegionToTheOutputSize) {
  // Left half black, right half white: a tall crop stretched to a square keeps the split column.
  cv::Mat frame(kFrame, CV_8UC3, cv::Scalar(0, 0, 0));
  frame(cv::Rect(320, 0, 320, 480)).setTo(cv::Scalar(255, 255, 255));
  const cv::Mat crop = urgr::cropUser(frame, cv::Rect2f(300, 100, 40, 60), cv::Size(64, 64), 6.5);
  ASSERT_EQ(crop.size(), cv::Size(64, 64));
  ASSERT_EQ(crop.type(), CV_8UC3);
  EXPECT_EQ(crop.at<cv::Vec3b>(32, 2)[0], 0);
  EXPECT_EQ(crop.at<cv::Vec3b>(32, 61)[0], 255);
}

TEST(CropUser, ShrinkingUsesAreaAveraging) {
  // A 1-px checkerboard averages to mid grey with INTER_AREA; bilinear would alias to 0 or 255.
  cv::Mat frame(kFrame, CV_8UC3);
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) frame.at<cv::Vec3b>(y, x) = ((x + y) % 2) ? cv::Vec3b(255, 255, 255) : cv::Vec3b(0, 0, 0);
  const cv::Mat crop = urgr::cropUser(frame, cv::Rect2f(100, 100, 200, 200), cv::Size(50, 50), 6.5);
  EXPECT_NEAR(crop.at<cv::Vec3b>(25, 25)[1], 128, 2);
}

TEST(CropUser, ThrowsWhenNothingIsLeftToCrop) {
  const cv::Mat frame(kFrame, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(urgr::cropUser(frame, cv::Rect2f(900, 900, 10, 10), cv::Size(64, 64), 6.5), urgr::Error);
  EXPECT_THROW(urgr::cropUser(frame, cv::Rect2f(10, 10, 10, 10), cv::Size(0, 64), 6.5), urgr::Error);
}

}  // namespace
