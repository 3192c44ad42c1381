#include <gtest/gtest.h>

#include "urgr/GestureStamped.h"
#include "urgr/common/gesture.hpp"

namespace {

TEST(Gesture, IdsFollowTheAuthorsLabelOrder) {
  EXPECT_EQ(urgr::gestureId(urgr::Gesture::None), 0);
  EXPECT_EQ(urgr::gestureId(urgr::Gesture::Pointing), 1);
  EXPECT_EQ(urgr::gestureId(urgr::Gesture::ThumbsDown), 2);
  EXPECT_EQ(urgr::gestureId(urgr::Gesture::ThumbsUp), 3);
  EXPECT_EQ(urgr::gestureId(urgr::Gesture::Stop), 4);
  EXPECT_EQ(urgr::gestureId(urgr::Gesture::Beckoning), 5);
}

TEST(Gesture, CoreIdsMatchTheMessageConstants) {
  EXPECT_EQ(urgr::GestureStamped::NONE, urgr::gestureId(urgr::Gesture::None));
  EXPECT_EQ(urgr::GestureStamped::POINTING, urgr::gestureId(urgr::Gesture::Pointing));
  EXPECT_EQ(urgr::GestureStamped::THUMBS_DOWN, urgr::gestureId(urgr::Gesture::ThumbsDown));
  EXPECT_EQ(urgr::GestureStamped::THUMBS_UP, urgr::gestureId(urgr::Gesture::ThumbsUp));
  EXPECT_EQ(urgr::GestureStamped::STOP, urgr::gestureId(urgr::Gesture::Stop));
  EXPECT_EQ(urgr::GestureStamped::BECKONING, urgr::gestureId(urgr::Gesture::Beckoning));
}

// Compiled from urgr/gestures.def: a gesture added there without its message constant does not build.
TEST(Gesture, EveryListedGestureHasItsMessageConstantAndName) {
  std::size_t listed = 0;
#define URGR_GESTURE(id, name, enumerator, constant)                          \
  EXPECT_EQ(urgr::GestureStamped::constant, id) << #constant;                 \
  EXPECT_EQ(urgr::gestureId(urgr::Gesture::enumerator), id) << #enumerator;   \
  EXPECT_EQ(urgr::gestureName(urgr::Gesture::enumerator), #name);             \
  EXPECT_EQ(urgr::gestureFromName(#name), urgr::Gesture::enumerator) << #name; \
  ++listed;
#include "urgr/common/gestures.def"
#undef URGR_GESTURE
  EXPECT_EQ(listed, urgr::kGestureCount);
}

TEST(Gesture, TheNameListIsInIdOrder) {
  EXPECT_EQ(urgr::gestureNameList(), "none, pointing, thumbs_down, thumbs_up, stop, beckoning");
}

TEST(Gesture, NamesRoundTrip) {
  const char* expected[] = {"none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"};
  for (std::size_t i = 0; i < urgr::kGestureCount; ++i) {
    const urgr::Gesture g = urgr::kAllGestures[i];
    EXPECT_EQ(urgr::gestureName(g), expected[i]);
    EXPECT_EQ(urgr::gestureFromName(expected[i]), g);
    EXPECT_EQ(urgr::gestureFromId(static_cast<int>(i)), g);
  }
}

TEST(Gesture, NameParsingIsForgivingAboutCaseAndDashesOnly) {
  EXPECT_EQ(urgr::gestureFromName("THUMBS-UP"), urgr::Gesture::ThumbsUp);
  EXPECT_EQ(urgr::gestureFromName("Stop"), urgr::Gesture::Stop);
  EXPECT_FALSE(urgr::gestureFromName("thumbsup"));
  EXPECT_FALSE(urgr::gestureFromName(""));
  EXPECT_FALSE(urgr::gestureFromName("wave"));
}

TEST(Gesture, OutOfRangeIdsAreRejected) {
  EXPECT_FALSE(urgr::gestureFromId(-1));
  EXPECT_FALSE(urgr::gestureFromId(6));
  EXPECT_FALSE(urgr::gestureFromId(255));
}

}  // namespace
