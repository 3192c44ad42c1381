// The real people of test/fixtures/pose/people.json (photos and video frames that Debian packages
// install), for the tests of the nets trained on real people.
#pragma once

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace urgr_test {

using json = nlohmann::json;
namespace fs = std::filesystem;

// ------------------------------------------------------------------------------ real photos and frames
/// The images of people.json, each read once (video frames by index, decoded in one pass per video).
class PeopleImages {
 public:
  PeopleImages() {
    std::ifstream in(std::filesystem::path(URGR_SOURCE_DIR) / "test" / "fixtures" / "pose" / "people.json");
    EXPECT_TRUE(in.good()) << "test/fixtures/pose/people.json";
    people_ = nlohmann::json::parse(in);
  }

  const json& people() const { return people_["people"]; }

  const json* person(const std::string& id) const {
    for (const json& p : people()) {
      if (p["id"] == id) return &p;
    }
    return nullptr;
  }

  /// The person's image or video frame; empty (and a test failure naming the package) when missing.
  const cv::Mat& imageOf(const json& person) {
    const std::string key = person["image"].get<std::string>() + "#" + std::to_string(person.value("frame", -1));
    auto found = cache_.find(key);
    if (found != cache_.end()) return found->second;
    const json& spec = people_["images"][person["image"].get<std::string>()];
    const std::string path = spec["path"];
    cv::Mat image;
    if (!fs::exists(path)) {
      ADD_FAILURE() << path << " is missing: install " << spec["package"].get<std::string>()
                    << " (scripts/install_deps.sh installs it)";
    } else if (!person.contains("frame")) {
      image = cv::imread(path, cv::IMREAD_COLOR);
      if (image.empty()) ADD_FAILURE() << "cannot decode " << path;
    } else {
      image = frame(path, person["frame"].get<int>());
    }
    return cache_.emplace(key, image).first->second;
  }

 private:
  cv::Mat frame(const std::string& path, int index) {
    // Every frame any person of this video needs, in one pass.
    std::vector<int> wanted;
    for (const json& p : people()) {
      if (p.contains("frame") && people_["images"][p["image"].get<std::string>()]["path"] == path) {
        wanted.push_back(p["frame"].get<int>());
      }
    }
    const int last = *std::max_element(wanted.begin(), wanted.end());
    cv::VideoCapture video(path);
    cv::Mat frame, result;
    for (int i = 0; i <= last; ++i) {
      if (!video.read(frame)) {
        ADD_FAILURE() << path << " ended before frame " << i;
        break;
      }
      if (std::find(wanted.begin(), wanted.end(), i) != wanted.end()) {
        cache_.emplace(videoKey(path, i), frame.clone());
      }
    }
    const auto found = cache_.find(videoKey(path, index));
    return found == cache_.end() ? cv::Mat() : found->second;
  }

  std::string videoKey(const std::string& path, int index) const {
    for (const auto& [name, spec] : people_["images"].items()) {
      if (spec["path"] == path) return name + "#" + std::to_string(index);
    }
    return path + "#" + std::to_string(index);
  }

  json people_;
  std::map<std::string, cv::Mat> cache_;
};

inline PeopleImages& peopleImages() {
  static PeopleImages images;
  return images;
}

}  // namespace urgr_test
