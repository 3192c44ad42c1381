// The pose's hands as a prior on the hand locator's heat map (hand_stage.hpp HandPrior): the prior's
// arithmetic, bad input, and where the shipped hand stage puts the hand on real people with it and
// without it (the wrists marked by hand in test/fixtures/pose/people.json).
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "people_images.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/crop.hpp"
#include "urgr/perception/hand_stage.hpp"
#include "urgr/perception/model_manifest.hpp"
#include "urgr/perception/pose_reading.hpp"
#include "urgr/perception/recognizer.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A 4 x 4 grid over a 40 x 40 region at (100, 200): cell (row i, col j) is centred at
// (105 + 10 j, 205 + 10 i).
const cv::Rect kRegion(100, 200, 40, 40);
constexpr int kGrid = 4;

TEST(HandPrior, AddsTheGainTimesTheWeightAtTheHandAndFallsOffWithDistance) {
  const std::vector<float> heat(16, 1.0f);
  urgr::HandPrior prior;
  prior.hands = {{125, 215}};  // the centre of cell (1, 2)
  prior.weights = {0.5f};
  prior.gain = 4;
  prior.sigma_over_box_height = 0.1;  // sigma = 10 px for a 100-px box
  const std::vector<float> out = urgr::withHandPrior(heat, kGrid, kRegion, 100, prior);
  ASSERT_EQ(out.size(), 16u);
  EXPECT_NEAR(out[1 * 4 + 2], 1.0 + 4 * 0.5, 1e-6);                      // at the hand: gain x weight
  EXPECT_NEAR(out[1 * 4 + 3], 1.0 + 2 * std::exp(-0.5), 1e-5);           // one sigma away
  EXPECT_NEAR(out[3 * 4 + 0], 1.0 + 2 * std::exp(-(20.0 * 20 + 20 * 20) / 200.0), 1e-5);  // cell (105, 235)
  // Two hands: each cell takes the nearer bump (the larger), not their sum.
  prior.hands.push_back({125, 215});
  prior.weights.push_back(1.0f);
  EXPECT_NEAR(urgr::withHandPrior(heat, kGrid, kRegion, 100, prior)[1 * 4 + 2], 1.0 + 4, 1e-6);
  // gain 0, or no hands: the heat map as it was.
  prior.gain = 0;
  EXPECT_EQ(urgr::withHandPrior(heat, kGrid, kRegion, 100, prior), heat);
}

TEST(HandPrior, AStrongPriorMovesAWeakPeakAndAWeakPriorDoesNot) {
  std::vector<float> heat(16, 0.0f);
  heat[3 * 4 + 0] = 3.0f;  // the locator's peak: the bottom-left cell (the feet)
  heat[0 * 4 + 3] = 2.0f;  // a second peak, top right, where the pose puts the hand
  urgr::HandPrior prior;
  prior.hands = {{135, 205}};
  prior.weights = {1.0f};
  prior.sigma_over_box_height = 0.05;
  for (const auto& [gain, moved] : std::vector<std::pair<double, bool>>{{0.5, false}, {2.0, true}}) {
    prior.gain = gain;
    const std::vector<float> out = urgr::withHandPrior(heat, kGrid, kRegion, 100, prior);
    const auto peak = std::max_element(out.begin(), out.end()) - out.begin();
    EXPECT_EQ(peak, moved ? 3 : 12) << "gain " << gain;
  }
}

TEST(HandPrior, BadInputIsAnErrorAndNonFiniteHandsAreSkipped) {
  const std::vector<float> heat(16, 0.0f);
  urgr::HandPrior prior;
  prior.gain = 2;
  prior.hands = {{std::numeric_limits<float>::quiet_NaN(), 210}, {1e30f, 1e30f}};
  prior.weights = {1.0f, 1.0f};
  const std::vector<float> out = urgr::withHandPrior(heat, kGrid, kRegion, 100, prior);
  for (float v : out) EXPECT_TRUE(std::isfinite(v));
  EXPECT_EQ(out, heat);  // the NaN hand skipped, the far one adds exp(-huge) = 0

  prior.weights = {1.0f};
  EXPECT_THROW(urgr::withHandPrior(heat, kGrid, kRegion, 100, prior), urgr::Error);  // 2 hands, 1 weight
  prior.weights = {1.0f, 1.0f};
  EXPECT_THROW(urgr::withHandPrior(std::vector<float>(15, 0.0f), kGrid, kRegion, 100, prior), urgr::Error);
  prior.gain = -1;
  EXPECT_THROW(urgr::withHandPrior(heat, kGrid, kRegion, 100, prior), urgr::Error);
  prior.gain = 2;
  EXPECT_THROW(urgr::withHandPrior(heat, kGrid, kRegion, 0, prior), urgr::Error);  // a box 0 px tall
  prior.sigma_over_box_height = std::numeric_limits<double>::infinity();
  EXPECT_THROW(urgr::withHandPrior(heat, kGrid, kRegion, 100, prior), urgr::Error);

  urgr::RecognizerConfig config;
  config.hand_pose_prior_gain = -0.5;
  EXPECT_THROW(config.validate(), urgr::Error);
  config.hand_pose_prior_gain = 2;
  config.hand_pose_prior_sigma = 0;
  EXPECT_THROW(config.validate(), urgr::Error);
}

// The real people whose wrists were marked by hand: where the shipped hand stage puts its hand square
// (0.45 x the box height) from the locator alone and with the shipped pose net's hands as a prior at
// the recognizer's default gain. A placement is right when the square holds a marked wrist (the photos
// do not say which hand gestures). The locator, trained on renders only, puts the square on a marked
// wrist for 4 of the 10 people and for 4 of the 7 whose pose shows a raised arm; with the prior 7 of 10,
// all 7 with a raised arm (the other three walk with their arms down: a hanging hand weighs a
// quarter, so the locator's own choice mostly stands there).
TEST(HandPrior, PutsTheHandStagesCropOnTheWristsOfRealPeople) {
  const urgr::ModelSelection models = urgr::selectModels(fs::path(URGR_SOURCE_DIR) / "models", {});
  ASSERT_FALSE(models.hand_locator_model.empty());
  ASSERT_FALSE(models.pose_model.empty());
  urgr::HandStage stage(models.hand_locator_model, models.hand_classifier_model);
  urgr::PoseEstimator pose(models.pose_model);
  const urgr::RecognizerConfig defaults;
  ASSERT_GT(defaults.hand_pose_prior_gain, 0) << "the prior is on by default";
  const double a = stage.locator().sidecar().crop_a.value_or(urgr::kDefaultCropRatio);
  const std::vector<double> gains = {0, 1, 2, 3, 5, 8, defaults.hand_pose_prior_gain};
  std::vector<int> hits(gains.size(), 0), raised_hits(gains.size(), 0);
  int people = 0, raised = 0;
  std::ostringstream table;
  for (const json& person : urgr_test::peopleImages().people()) {
    if (person["wrists"].empty()) continue;
    const cv::Mat& image = urgr_test::peopleImages().imageOf(person);
    if (image.empty()) continue;
    ++people;
    const auto b = person["box"].get<std::vector<float>>();
    const cv::Rect2f box(b[0], b[1], b[2], b[3]);
    const cv::Rect region = urgr::cropRegion(box, image.size(), a);
    const cv::Mat crop = urgr::cropUser(image, box, stage.locator().inputSize(), a);
    const urgr::FramePart part = stage.keepFramePart(image, region, box.height);
    const urgr::LocatedHand located = stage.locateHand(crop, region, box.height, part);
    const urgr::Pose body = pose.estimate(image, box);
    const bool arm_raised = urgr::gesturingArm(body).has_value();
    raised += arm_raised;
    table << "  " << person["id"].get<std::string>() << ":";
    for (std::size_t k = 0; k < gains.size(); ++k) {
      const urgr::HandPrior prior = urgr::handPriorFromPose(body, gains[k], defaults.hand_pose_prior_sigma,
                                                           defaults.hand_pose_prior_idle_weight);
      const cv::Rect square = stage.handRegionAt(stage.priorPeak(located.location, region, box.height, prior).first,
                                                 box.height);
      bool hit = false;
      for (const auto& [name, mark] : person["wrists"].items()) {
        hit = hit || square.contains(cv::Point(mark[0].get<int>(), mark[1].get<int>()));
      }
      hits[k] += hit;
      raised_hits[k] += hit && arm_raised;
      table << " " << (hit ? "hit" : "miss");
    }
    table << (arm_raised ? "  (an arm raised or held out)" : "") << "\n";
  }
  std::cout << "[ hand prior ] the hand square on a marked wrist, gains";
  for (double g : gains) std::cout << " " << g;
  std::cout << ":\n" << table.str() << "  of " << people << ":";
  for (int h : hits) std::cout << " " << h;
  std::cout << "; of the " << raised << " with an arm raised or held out:";
  for (int h : raised_hits) std::cout << " " << h;
  std::cout << "\n";
  ASSERT_EQ(people, 10);
  const int locator = hits.front(), shipped = hits.back();
  EXPECT_GE(shipped, locator + 3) << "the prior must put the hand on real people's wrists more often than the locator";
  EXPECT_GE(raised, 6);
  EXPECT_EQ(raised_hits.back(), raised) << "where the pose sees a raised arm the crop must be on a marked wrist";
  RecordProperty("locator_alone", std::to_string(locator) + " of " + std::to_string(people));
  RecordProperty("with_pose_prior", std::to_string(shipped) + " of " + std::to_string(people));
}

}  // namespace
