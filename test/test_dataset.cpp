#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "urgr/data/dataset.hpp"
#include "urgr/common/error.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() /
              ("urgr_test_dataset_" + std::to_string(::getpid()) + "_" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  void writeLabels(const std::string& text) {
    fs::create_directories(folder_);
    std::ofstream(folder_ / "labels.jsonl", std::ios::binary) << text;
  }
  std::string readLabels() const {
    std::ifstream in(folder_ / "labels.jsonl", std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  std::string errorOfRead() const {
    try {
      urgr::Dataset::read(folder_.string());
    } catch (const urgr::Error& e) {
      return e.what();
    }
    return "";
  }

  fs::path folder_;
};

cv::Mat pattern(int seed) {
  cv::Mat image(48, 64, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

TEST_F(DatasetTest, ReadsEveryFieldAndKeepsFreeKeys) {
  writeLabels(
      R"({"image": "images/a.jpg", "gesture": "thumbs_up", "distance_m": 12.5, "person_box": [10, 20, 30, 60], "arm": "left", "hr_image": "hr/a.jpg", "camera": {"fx": 500, "fy": 501, "cx": 320, "cy": 240, "width": 640, "height": 480, "height_m": 1.2}, "split": "test", "seed": 7, "background": "meadow"})"
      "\n\n"
      R"({"image": "images/b.jpg", "gesture": "NONE", "distance_m": null, "person_box": null, "arm": null})"
      "\n");
  const auto dataset = urgr::Dataset::read(folder_.string());
  ASSERT_EQ(dataset.records.size(), 2u);
  EXPECT_TRUE(dataset.warnings.empty());
  const auto& a = dataset.records[0];
  EXPECT_EQ(a.image, "images/a.jpg");
  EXPECT_EQ(a.gesture, urgr::Gesture::ThumbsUp);
  EXPECT_DOUBLE_EQ(a.distance_m, 12.5);
  ASSERT_TRUE(a.person_box);
  EXPECT_EQ(*a.person_box, cv::Rect2d(10, 20, 30, 60));
  EXPECT_EQ(a.arm, "left");
  EXPECT_EQ(a.hr_image, "hr/a.jpg");
  ASSERT_TRUE(a.camera);
  EXPECT_DOUBLE_EQ(a.camera->fy, 501);
  EXPECT_EQ(a.camera->width, 640);
  EXPECT_EQ(a.split, "test");
  EXPECT_EQ(a.line, 1);
  EXPECT_EQ(a.toJson()["seed"], 7);
  EXPECT_EQ(a.toJson()["camera"]["height_m"], 1.2);
  EXPECT_EQ(a.toJson(), json::parse(readLabels().substr(0, readLabels().find('\n'))));

  const auto& b = dataset.records[1];
  EXPECT_EQ(b.line, 3) << "blank lines are skipped but counted";
  EXPECT_EQ(b.gesture, urgr::Gesture::None);
  EXPECT_TRUE(std::isnan(b.distance_m));
  EXPECT_FALSE(b.person_box);
  EXPECT_EQ(b.arm, "");
  EXPECT_EQ(dataset.pathOf(b.image), (folder_ / "images/b.jpg").string());
}

TEST_F(DatasetTest, BadRecordsNameFileLineAndKey) {
  const std::string path = (folder_ / "labels.jsonl").string();
  writeLabels("{\"image\": \"a.png\", \"gesture\": \"stop\", \"distance_m\": 3}\n{\"image\": \"b.png\", \"gesture\": \"wave\"}\n");
  EXPECT_NE(errorOfRead().find(path + ":2: unknown gesture \"wave\""), std::string::npos) << errorOfRead();
  writeLabels("{\"gesture\": \"stop\"}\n");
  EXPECT_NE(errorOfRead().find(":1: \"image\""), std::string::npos) << errorOfRead();
  writeLabels("{\"image\": \"a.png\", \"gesture\": \"stop\", \"person_box\": [1, 2, 0, 4]}\n");
  EXPECT_NE(errorOfRead().find("person_box"), std::string::npos) << errorOfRead();
  writeLabels("{\"image\": \"a.png\", \"gesture\": \"stop\", \"distance_m\": \"far\"}\n");
  EXPECT_NE(errorOfRead().find("distance_m"), std::string::npos) << errorOfRead();
  writeLabels("{\"image\": \"a.png\", \"gesture\": \"stop\", \"camera\": {\"fx\": 1}}\n");
  EXPECT_NE(errorOfRead().find("camera"), std::string::npos) << errorOfRead();
  writeLabels("{\"image\": \"a.png\", \"gesture\": \"stop\", \"arm\": \"both\"}\n");
  EXPECT_NE(errorOfRead().find("arm"), std::string::npos) << errorOfRead();
  writeLabels("not json\n{\"image\": \"a.png\", \"gesture\": \"stop\"}\n");
  EXPECT_NE(errorOfRead().find(path + ":1: not JSON"), std::string::npos) << errorOfRead();
  fs::remove(folder_ / "labels.jsonl");
  EXPECT_NE(errorOfRead().find("no labels file"), std::string::npos) << errorOfRead();
  fs::remove_all(folder_);
  EXPECT_NE(errorOfRead().find("no such folder"), std::string::npos) << errorOfRead();
}

TEST_F(DatasetTest, AnInterruptedLastLineIsSkippedAndTheSamplesBeforeItStayReadable) {
  writeLabels("{\"image\": \"a.png\", \"gesture\": \"stop\"}\n{\"image\": \"b.png\", \"gest");
  const auto dataset = urgr::Dataset::read(folder_.string());
  ASSERT_EQ(dataset.records.size(), 1u);
  ASSERT_EQ(dataset.warnings.size(), 1u);
  EXPECT_NE(dataset.warnings[0].find(":2: unfinished last line"), std::string::npos);
}

TEST_F(DatasetTest, WriterWritesImageBeforeLabelAndRoundTripsLosslessly) {
  const cv::Mat image = pattern(1), hr = pattern(2);
  {
    urgr::DatasetWriter writer(folder_.string());
    urgr::DatasetRecord record;
    record.gesture = urgr::Gesture::Beckoning;
    record.distance_m = 21.25;
    record.person_box = cv::Rect2d(1.5, 2, 10, 20);
    record.arm = "right";
    record.extra = {{"operator", "ana"}};
    const auto written = writer.add("000001.png", image, record, hr);
    EXPECT_EQ(written.image, "images/000001.png");
    EXPECT_EQ(written.hr_image, "hr/000001.png");
    EXPECT_TRUE(writer.exists("000001.png"));
    EXPECT_THROW(writer.add("000001.png", image, record), urgr::Error) << "a sample is never overwritten";
    EXPECT_THROW(writer.add("../x.png", image, record), urgr::Error);
    EXPECT_THROW(writer.add("empty.png", cv::Mat(), record), urgr::Error);
  }
  const auto dataset = urgr::Dataset::read(folder_.string());
  ASSERT_EQ(dataset.records.size(), 1u) << readLabels();
  const auto& r = dataset.records[0];
  EXPECT_EQ(r.gesture, urgr::Gesture::Beckoning);
  EXPECT_DOUBLE_EQ(r.distance_m, 21.25);
  EXPECT_EQ(*r.person_box, cv::Rect2d(1.5, 2, 10, 20));
  EXPECT_EQ(r.arm, "right");
  EXPECT_EQ(r.extra["operator"], "ana");
  const cv::Mat back = cv::imread(dataset.pathOf(r.image), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(back.size(), image.size());
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0) << "PNG is lossless";
  EXPECT_EQ(cv::norm(cv::imread(dataset.pathOf(r.hr_image)), hr, cv::NORM_INF), 0);
  for (const auto& entry : fs::recursive_directory_iterator(folder_)) {
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << "temporary left behind: " << entry.path();
  }
}

TEST_F(DatasetTest, WriterAppendsToAnExistingDatasetAfterCuttingAnUnfinishedLine) {
  writeLabels("{\"image\": \"images/old.png\", \"gesture\": \"stop\", \"distance_m\": 2}\n{\"image\": \"imag");
  {
    urgr::DatasetWriter writer(folder_.string());
    urgr::DatasetRecord record;
    record.gesture = urgr::Gesture::Pointing;
    record.distance_m = 4;
    writer.add("new.png", pattern(3), record);
  }
  const auto dataset = urgr::Dataset::read(folder_.string());
  EXPECT_TRUE(dataset.warnings.empty()) << readLabels();
  ASSERT_EQ(dataset.records.size(), 2u) << readLabels();
  EXPECT_EQ(dataset.records[0].image, "images/old.png");
  EXPECT_EQ(dataset.records[1].image, "images/new.png");
  EXPECT_EQ(dataset.records[1].gesture, urgr::Gesture::Pointing);
}

TEST_F(DatasetTest, AtomicWriteReplacesWholeFilesAndNamesUnwritablePaths) {
  fs::create_directories(folder_);
  const std::string path = (folder_ / "f.txt").string();
  urgr::writeFileAtomically(path, "one");
  urgr::writeFileAtomically(path, "two");
  std::ifstream in(path);
  std::string text;
  in >> text;
  EXPECT_EQ(text, "two");
  try {
    urgr::writeFileAtomically((folder_ / "missing" / "f.txt").string(), "x");
    FAIL() << "expected urgr::Error";
  } catch (const urgr::Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
  EXPECT_THROW(urgr::writeImageAtomically((folder_ / "x.unknownext").string(), pattern(1)), urgr::Error);
}

TEST_F(DatasetTest, AFullDiskIsAClearErrorNamingTheFile) {
  // /dev/full answers every write with ENOSPC: the labels file pointed at it is a disk that filled up
  // after the image was written.
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full here";
  fs::create_directories(folder_);
  fs::create_symlink("/dev/full", folder_ / "labels.jsonl");
  urgr::DatasetWriter writer(folder_.string());
  urgr::DatasetRecord record;
  record.gesture = urgr::Gesture::Stop;
  record.distance_m = 3;
  try {
    writer.add("full.png", pattern(4), record);
    FAIL() << "expected urgr::Error on a full disk";
  } catch (const urgr::Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("labels.jsonl"), std::string::npos) << message;
    EXPECT_NE(message.find(std::strerror(ENOSPC)), std::string::npos) << message;
  }
}

}  // namespace
