// The files the runtime reads: model bytes checked against their sidecar's sha256, still images read
// so that a damaged one is an error, and frames refused by size before any work.
#include <filesystem>
#include <fstream>
#include <utility>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "file_helpers.hpp"
#include "parity_helpers.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/gesture_classifier.hpp"
#include "urgr/common/image_file.hpp"
#include "urgr/models/onnx_net.hpp"
#include "urgr/perception/person_detector.hpp"
#include "urgr/perception/model_manifest.hpp"
#include "urgr/perception/recognizer.hpp"
#include "urgr/models/sha256.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kShippedModels = fs::path(URGR_SOURCE_DIR) / "models";
const fs::path kTestModels = fs::path(URGR_TEST_MODELS_DIR);

using urgr_test::errorOf;
using urgr_test::readBytes;
using urgr_test::TempDir;
using urgr_test::writeBytes;

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(urgr::sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(urgr::sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(urgr::sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(urgr::sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, AgreesWithSha256sumOnTheShippedModels) {
  for (const char* name : {"person_detector.onnx", "hand_locator.onnx", "hand_classifier.onnx"}) {
    EXPECT_EQ(urgr::sha256Hex(readBytes(kShippedModels / name)), urgr_test::sha256Of(kShippedModels / name)) << name;
  }
}

// Before: 2000 bytes flipped in person_detector.onnx (same size, its own sidecar) loaded without a
// word and read a beckoning frame as pointing.
TEST(ModelFiles, ACorruptedModelIsRefusedNamingBothFiles) {
  TempDir dir;
  for (const char* name : {"person_detector.onnx", "person_detector.json"}) {
    fs::copy_file(kShippedModels / name, dir.path / name);
  }
  const fs::path onnx = dir.path / "person_detector.onnx";
  std::string bytes = readBytes(onnx);
  for (std::size_t i = 0; i < 2000; ++i) bytes[bytes.size() / 2 + i] ^= 0x5a;
  writeBytes(onnx, bytes);
  const std::string error = errorOf([&] { urgr::PersonDetector detector(onnx.string(), urgr::PersonDetectorOptions{}); });
  EXPECT_NE(error.find(onnx.string()), std::string::npos) << error;
  EXPECT_NE(error.find((dir.path / "person_detector.json").string()), std::string::npos) << error;
  EXPECT_NE(error.find("record_model_hash.py"), std::string::npos) << "says how to re-record: " << error;
  // Truncated the same.
  writeBytes(onnx, readBytes(kShippedModels / "person_detector.onnx").substr(0, 100000));
  EXPECT_NE(errorOf([&] { urgr::PersonDetector detector(onnx.string(), urgr::PersonDetectorOptions{}); }).find("does not match"), std::string::npos);
}

TEST(ModelFiles, ASidecarWithoutAHashIsRefusedAndEveryShippedModelMatches) {
  TempDir dir;
  fs::copy_file(kTestModels / "gvit.onnx", dir.path / "gvit.onnx");
  json sidecar = json::parse(readBytes(kTestModels / "gvit.json"));
  sidecar.erase("onnx_sha256");
  writeBytes(dir.path / "gvit.json", sidecar.dump());
  const std::string error = errorOf([&] { urgr::GestureClassifier c((dir.path / "gvit.onnx").string()); });
  EXPECT_NE(error.find("records no \"onnx_sha256\""), std::string::npos) << error;
  // Every model that ships (and its alternative pair) loads: its hash is recorded and matches.
  for (const auto& entry : fs::recursive_directory_iterator(kShippedModels)) {
    if (entry.path().extension() != ".onnx") continue;
    const urgr::ModelSidecar s = urgr::ModelSidecar::load(urgr::ModelSidecar::pathFor(entry.path().string()));
    EXPECT_NO_THROW(urgr::verifyModelBytes(readBytes(entry.path()), entry.path().string(), s)) << entry.path();
  }
}

std::string jpegOf(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  cv::randu(image, 0, 255);
  std::vector<uchar> encoded;
  cv::imencode(".jpg", image, encoded);
  return std::string(encoded.begin(), encoded.end());
}

// The shipped manifest with the pose switched off (urgr_eval --pose none, ~pose_model none): the hand
// landmarks, which read the hand the pose shows, go with it instead of failing the recognizer's start;
// asked for explicitly without a pose they still fail it, naming both.
TEST(ModelManifest, ThePoseOffTakesTheManifestsHandLandmarksWithIt) {
  const fs::path shipped = fs::path(URGR_SOURCE_DIR) / "models";
  const urgr::ModelSelection full = urgr::selectModels(shipped.string(), {});
  ASSERT_FALSE(full.pose_model.empty());
  ASSERT_FALSE(full.hand_landmarks_model.empty()) << "the shipped manifest runs the hand landmarks";

  urgr::ModelOverrides no_pose;
  no_pose.pose_model = "none";
  const urgr::ModelSelection off = urgr::selectModels(shipped.string(), no_pose);
  EXPECT_TRUE(off.pose_model.empty());
  EXPECT_TRUE(off.hand_landmarks_model.empty());
  bool said = false;
  for (const std::string& note : off.notes) said = said || note.find("hand landmarks: off") != std::string::npos;
  EXPECT_TRUE(said) << "a note says why the landmarks are off";
  urgr::RecognizerConfig config;
  off.applyTo(config);
  EXPECT_NO_THROW(config.validate());

  no_pose.hand_landmarks_model = full.hand_landmarks_model;
  const urgr::ModelSelection asked = urgr::selectModels(shipped.string(), no_pose);
  EXPECT_EQ(asked.hand_landmarks_model, full.hand_landmarks_model);
  urgr::RecognizerConfig explicit_config;
  explicit_config.hand_landmarks_model = asked.hand_landmarks_model;
  explicit_config.pose_model = asked.pose_model;
  try {
    urgr::Recognizer recognizer(explicit_config);
    ADD_FAILURE() << "landmarks asked for without a pose must be refused";
  } catch (const urgr::Error& e) {
    EXPECT_NE(std::string(e.what()).find("pose_model"), std::string::npos) << e.what();
  }
}

// The shipped manifest's quick read (the one-locator pair ahead of the two-locator one): on by default,
// off when asked, and gone with a gesture model named by hand (its threshold was chosen for this pair).
TEST(ModelManifest, TheQuickReadComesWithTheManifestsHandStageOnly) {
  const urgr::ModelSelection full = urgr::selectModels(kShippedModels.string(), {});
  ASSERT_FALSE(full.hand_quick_locator_model.empty());
  EXPECT_TRUE(fs::equivalent(full.hand_quick_locator_model, kShippedModels / "single_locator" / "hand_locator.onnx"));
  EXPECT_TRUE(fs::equivalent(full.hand_quick_classifier_model, kShippedModels / "single_locator" / "hand_classifier.onnx"));
  EXPECT_GT(full.hand_quick_min_confidence, 0.0);
  EXPECT_LE(full.hand_quick_min_confidence, 1.0);
  urgr::RecognizerConfig config;
  full.applyTo(config);
  EXPECT_EQ(config.hand_quick_locator_model, full.hand_quick_locator_model);
  EXPECT_EQ(config.hand_quick_min_confidence, full.hand_quick_min_confidence);
  EXPECT_NO_THROW(config.validate());

  const auto noted = [](const urgr::ModelSelection& s, const std::string& what) {
    for (const std::string& note : s.notes) {
      if (note.find(what) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(noted(full, "hand quick read: " + full.hand_quick_locator_model));
  urgr::ModelOverrides off;
  off.hand_quick_read = false;
  const urgr::ModelSelection without = urgr::selectModels(kShippedModels.string(), off);
  EXPECT_TRUE(without.hand_quick_locator_model.empty());
  EXPECT_TRUE(without.hand_quick_classifier_model.empty());
  EXPECT_EQ(without.hand_locator_model, full.hand_locator_model);
  EXPECT_TRUE(noted(without, "hand quick read: off (asked for)"));
  urgr::ModelOverrides other_pair;
  other_pair.hand_locator_model = full.hand_quick_locator_model;
  other_pair.hand_classifier_model = full.hand_quick_classifier_model;
  const urgr::ModelSelection replaced = urgr::selectModels(kShippedModels.string(), other_pair);
  EXPECT_TRUE(replaced.hand_quick_locator_model.empty());
  EXPECT_TRUE(noted(replaced, "which a model flag replaced"));
  // The one-locator folder's manifest has none: its pair is the cheap one already.
  EXPECT_TRUE(urgr::selectModels((kShippedModels / "single_locator").string(), {}).hand_quick_locator_model.empty());
}

TEST(ModelManifest, AMalformedQuickReadIsRefusedNamingTheKey) {
  TempDir dir;
  for (const char* name : {"hand_locator.onnx", "hand_classifier.onnx", "quick_locator.onnx", "quick_classifier.onnx"}) {
    writeBytes(dir.path / name, "x");
  }
  const auto manifest = [&](const std::string& quick) {
    writeBytes(dir.path / "recognizer.json",
               R"({"format": "urgr-recognizer-manifest", "version": 1, "detector_model": "", "hqnet_model": "",
                  "classifier_model": "", "hand_locator_model": "hand_locator.onnx",
                  "hand_classifier_model": "hand_classifier.onnx", "pose_model": "", "hand_quick_read": )" +
                   quick + "}");
    return errorOf([&] { urgr::selectModels(dir.path.string(), {}); });
  };
  const std::string files = R"("hand_locator_model": "quick_locator.onnx", "hand_classifier_model": "quick_classifier.onnx")";
  EXPECT_EQ(manifest("{" + files + R"(, "min_confidence": 0.85})"), "");
  EXPECT_EQ(urgr::selectModels(dir.path.string(), {}).hand_quick_min_confidence, 0.85);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {R"("quick_locator.onnx")", "must be an object"},
      {"{" + files + "}", "lacks \"min_confidence\""},
      {R"({"hand_locator_model": "quick_locator.onnx", "min_confidence": 0.9})", "lacks \"hand_classifier_model\""},
      {"{" + files + R"(, "min_confidence": 0})", "in (0, 1]"},
      {"{" + files + R"(, "min_confidence": 1.5})", "in (0, 1]"},
      {"{" + files + R"(, "min_confidence": "0.9"})", "in (0, 1]"},
      {R"({"hand_locator_model": "missing.onnx", "hand_classifier_model": "quick_classifier.onnx", "min_confidence": 0.9})",
       "missing.onnx, which does not exist"},
      {R"({"hand_locator_model": "", "hand_classifier_model": "", "min_confidence": 0.9})", "names no file"},
      {R"({"hand_locator_model": 3, "hand_classifier_model": "quick_classifier.onnx", "min_confidence": 0.9})",
       "\"hand_locator_model\" must be a file name"},
  };
  for (const auto& [quick, expected] : bad) {
    const std::string error = manifest(quick);
    EXPECT_NE(error.find(expected), std::string::npos) << quick << " -> " << error;
    EXPECT_NE(error.find("recognizer.json"), std::string::npos) << error;
  }
}

// models/single_locator/recognizer.json: the shipped recognizer with the one-locator pair. Its other
// stages are the very files of models/ (not copies that could drift), and the pair loads as a pair
// (the classifier's locator probe matches).
TEST(ModelManifest, TheOneLocatorManifestRunsTheShippedStagesWithItsOwnPair) {
  const fs::path shipped = fs::path(URGR_SOURCE_DIR) / "models";
  const urgr::ModelSelection full = urgr::selectModels(shipped.string(), {});
  const urgr::ModelSelection single = urgr::selectModels((shipped / "single_locator").string(), {});
  for (const auto& [a, b] : {std::pair{full.detector_model, single.detector_model},
                             std::pair{full.pose_model, single.pose_model},
                             std::pair{full.hand_landmarks_model, single.hand_landmarks_model}}) {
    ASSERT_FALSE(b.empty());
    EXPECT_TRUE(fs::equivalent(a, b)) << a << " / " << b;
  }
  EXPECT_TRUE(fs::equivalent(single.hand_locator_model, shipped / "single_locator" / "hand_locator.onnx"));
  EXPECT_TRUE(fs::equivalent(single.hand_classifier_model, shipped / "single_locator" / "hand_classifier.onnx"));
  EXPECT_TRUE(single.classifier_model.empty());
  EXPECT_TRUE(single.hqnet_model.empty());
  urgr::RecognizerConfig config;
  single.applyTo(config);
  EXPECT_NO_THROW(urgr::Recognizer recognizer(config));
}

TEST(ImageFile, AWholeJpegPassesATruncatedOneDoesNot) {
  const std::string jpeg = jpegOf(64, 48);
  EXPECT_EQ(urgr::jpegStructureProblem(jpeg), "");
  EXPECT_EQ(urgr::jpegStructureProblem(jpeg + std::string(300, '\x7f')), "") << "a trailer after the image";
  for (double keep : {0.2, 0.5, 0.9, 0.999}) {
    const std::string cut = jpeg.substr(0, static_cast<std::size_t>(jpeg.size() * keep));
    EXPECT_NE(urgr::jpegStructureProblem(cut).find("truncated"), std::string::npos) << keep;
  }
  EXPECT_NE(urgr::jpegStructureProblem("not a jpeg"), "");
}

TEST(ImageFile, ReadImageFileNamesWhatIsWrong) {
  TempDir dir;
  EXPECT_NE(errorOf([&] { urgr::readImageFile(dir.path.string()); }).find("not a regular file"), std::string::npos);
  EXPECT_NE(errorOf([&] { urgr::readImageFile((dir.path / "absent.png").string()); }).find("no such file"),
            std::string::npos);
  const std::string jpeg = jpegOf(64, 48);
  writeBytes(dir.path / "whole.jpg", jpeg);
  EXPECT_EQ(urgr::readImageFile((dir.path / "whole.jpg").string()).size(), cv::Size(64, 48));
  writeBytes(dir.path / "cut.jpg", jpeg.substr(0, jpeg.size() / 2));
  EXPECT_NE(errorOf([&] { urgr::readImageFile((dir.path / "cut.jpg").string()); }).find("truncated"), std::string::npos);
  writeBytes(dir.path / "noise.png", std::string(500, 'x'));
  EXPECT_NE(errorOf([&] { urgr::readImageFile((dir.path / "noise.png").string()); }).find("cannot decode"),
            std::string::npos);
}

TEST(FrameSize, FramesAboveTheLimitAreRefusedBeforeAnyWork) {
  urgr::RecognizerConfig config;
  EXPECT_EQ(config.checkFrameSize(640, 480), "");
  EXPECT_EQ(config.checkFrameSize(1920, 1080), "");
  EXPECT_NE(config.checkFrameSize(8000, 6000).find("max_image_width"), std::string::npos);
  EXPECT_NE(config.checkFrameSize(640, 4000).find("larger"), std::string::npos);
  EXPECT_NE(config.checkFrameSize(8, 8).find("smaller"), std::string::npos);
  urgr::Recognizer recognizer(config);  // no models: the whole frame is the user
  EXPECT_NO_THROW(recognizer.recognize(cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(90))));
  const std::string error = errorOf([&] { recognizer.recognize(cv::Mat(2200, 4000, CV_8UC3, cv::Scalar::all(90))); });
  EXPECT_NE(error.find("4000x2200"), std::string::npos) << error;
  config.max_image_width = 10;
  EXPECT_THROW(config.validate(), urgr::Error);
}

}  // namespace
