// urgr_image: the recognizer on still images, no ROS master needed (like apriltag_ros's single-image
// detector). Prints one JSON object per image on stdout.
//
//   urgr_image [--models DIR] [--detector F] [--hqnet F] [--classifier F | --hand-locator F --hand-classifier F]
//              [--hand-mirror-read model|on|off] [--hand-quick-read on|off] [--user-policy P] [--camera-info FILE] [--hfov-deg D]
//              [--tiles N] [--score-threshold T] [--annotate DIR] IMAGE...
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "command_line.hpp"
#include "urgr/perception/annotate.hpp"
#include "urgr/common/error.hpp"
#include "urgr/common/image_file.hpp"
#include "urgr/perception/recognizer.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

void usage(std::ostream& out) {
  out << "usage: urgr_image [--models DIR] [--detector F] [--hqnet F] [--classifier F | --hand-locator F --hand-classifier F]\n"
         "                  [--hand-mirror-read model|on|off] [--hand-quick-read on|off] [--user-policy P] [--camera-info FILE] [--hfov-deg D]\n"
         "                  [--tiles N] [--score-threshold T] [--annotate DIR] IMAGE...\n"
         "  --models DIR       models folder (default: " URGR_MODELS_DIR "): its recognizer.json names each\n"
         "                       stage's file (without one: person_detector, hqnet, gvit or hand_locator + hand_classifier .onnx)\n"
         "  --detector/--hqnet/--classifier F   an explicit model file (must load); \"\" or none = stage off\n"
         "  --hand-locator F --hand-classifier F  the hand stage instead of --classifier (both must load)\n"
         "  --pose F           the body-pose net (keypoints in \"pose\", the gesturing arm in \"arm\")\n"
         "  --hand-landmarks F the hand-landmark net (the gesturing hand's 21 points in \"hand_landmarks\")\n"
         "  --camera-info FILE a ROS camera_info YAML (camera_calibration format) for distances\n"
         "  --hfov-deg D       without --camera-info: assume a pinhole camera of this field of view (default 65)\n"
         "  --user-policy P    who is the user among several people: highest_score (default), largest_box or\n"
         "                     gesturing (the one the gesture guess reads as gesturing; urgr_node's ~user_policy)\n"
         "  --tiles N          zoomed tiles of the 3x3 grid searched besides the full frame (default 9: a still\n"
         "                     image has no next frame to search the rest in; urgr_node's ~tiles_per_frame is 2)\n"
         "  --score-threshold T  person detector score a box needs, (0, 1] (urgr_node's ~score_threshold, 0.35)\n"
         "  --annotate DIR     also write each image with the overlay drawn, as DIR/<name>.png\n"
         "Prints one JSON object per image; exits 1 on an unreadable image or model, 2 on bad usage.\n";
}

urgr::CameraIntrinsics readCameraInfoYaml(const std::string& path) {
  try {
    const YAML::Node doc = YAML::LoadFile(path);
    urgr::CameraIntrinsics camera;
    camera.width = doc["image_width"].as<int>();
    camera.height = doc["image_height"].as<int>();
    const auto k = doc["camera_matrix"]["data"].as<std::vector<double>>();
    if (k.size() != 9) throw urgr::Error("camera_matrix.data must hold 9 numbers");
    camera.fx = k[0];
    camera.cx = k[2];
    camera.fy = k[4];
    camera.cy = k[5];
    if (!camera.valid()) throw urgr::Error("non-positive focal length or image size");
    return camera;
  } catch (const YAML::Exception& e) {
    throw urgr::Error("camera info " + path + ": " + e.what());
  } catch (const urgr::Error& e) {
    throw urgr::Error("camera info " + path + ": " + e.what());
  }
}

json box(const cv::Rect2f& b) { return json::array({b.x, b.y, b.width, b.height}); }

json finiteOrNull(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

}  // namespace

int main(int argc, char** argv) {
  std::string models_dir = URGR_MODELS_DIR;
  urgr::tools::ModelFlags model_flags("urgr_image");
  std::string camera_info, annotate_dir;
  double hfov_deg = 65.0;
  urgr::UserPolicy user_policy = urgr::UserPolicy::HighestScore;
  int tiles = 9;
  std::optional<double> score_threshold;
  std::vector<std::string> images;
  urgr::tools::CommandLine args("urgr_image", argc, argv, usage);
  while (args.next()) {
    const std::string& arg = args.arg();
    if (arg == "-h" || arg == "--help") {
      usage(std::cout);
      return 0;
    } else if (arg == "--models") {
      models_dir = args.value();
    } else if (model_flags.take(arg, [&] { return args.value(); })) {
    } else if (arg == "--camera-info") {
      camera_info = args.value();
    } else if (arg == "--user-policy") {
      user_policy = args.userPolicy();
    } else if (arg == "--tiles") {
      tiles = args.integer(0, 9);
    } else if (arg == "--score-threshold") {
      score_threshold = args.number(0.01, 1);
    } else if (arg == "--hfov-deg") {
      hfov_deg = args.number(1, 179);
    } else if (arg == "--annotate") {
      annotate_dir = args.value();
    } else if (args.isFlag()) {
      args.unknown();
    } else {
      images.push_back(arg);
    }
  }
  if (images.empty()) {
    usage(std::cerr);
    return 2;
  }

  urgr::RecognizerConfig config;
  config.finder.policy = user_policy;
  config.finder.tiles_per_frame = tiles;
  if (score_threshold) config.detector.score_threshold = static_cast<float>(*score_threshold);

  std::unique_ptr<urgr::Recognizer> recognizer;
  urgr::CameraIntrinsics camera;
  bool have_camera_file = false;
  try {
    model_flags.apply(models_dir, config);
    recognizer = std::make_unique<urgr::Recognizer>(config);
    if (!camera_info.empty()) {
      camera = readCameraInfoYaml(camera_info);
      have_camera_file = true;
    }
    if (!annotate_dir.empty()) fs::create_directories(annotate_dir);
  } catch (const std::exception& e) {
    std::cerr << "urgr_image: " << e.what() << "\n";
    return 1;
  }

  int status = 0;
  for (const std::string& path : images) {
    cv::Mat image;
    try {
      image = urgr::readImageFile(path);
    } catch (const std::exception& e) {
      std::cerr << "urgr_image: " << e.what() << "\n";
      status = 1;
      continue;
    }
    try {
      if (!have_camera_file) {
        camera = urgr::CameraIntrinsics::fromFieldOfView(image.cols, image.rows, hfov_deg * M_PI / 180.0);
      }
      recognizer->reset();  // independent photos: no tracked user carries over from the last one
      const urgr::Recognition r = recognizer->recognize(image, &camera);
      json out;
      out["image"] = path;
      out["width"] = image.cols;
      out["height"] = image.rows;
      out["persons"] = json::array();
      for (const auto& p : r.persons) out["persons"].push_back({{"box", box(p.box)}, {"score", p.score}});
      out["user"] = r.user_found() ? json(r.user) : json(nullptr);
      out["search_regions"] = json::array();
      for (const auto& region : r.search_regions) out["search_regions"].push_back({region.x, region.y, region.width, region.height});
      out["gesture"] = r.classified ? json(std::string(urgr::gestureName(r.scores.gesture))) : json(nullptr);
      out["gesture_id"] = r.classified ? json(urgr::gestureId(r.scores.gesture)) : json(nullptr);
      out["confidence"] = r.classified ? json(r.scores.confidence) : json(nullptr);
      out["probabilities"] = json::object();
      if (r.classified) {
        for (auto g : urgr::kAllGestures) {
          out["probabilities"][std::string(urgr::gestureName(g))] = r.scores.probabilities[urgr::gestureId(g)];
        }
      }
      out["distance_m"] = finiteOrNull(r.position.range_m);
      out["bearing_rad"] = finiteOrNull(r.position.bearing_rad);
      out["enhanced"] = r.enhanced;
      out["hand"] = r.hand_located ? json{{"region", {r.hand_region.x, r.hand_region.y, r.hand_region.width,
                                                      r.hand_region.height}},
                                          {"confidence", r.hand_confidence},
                                          // "answered": the quick read's answer stood; "passed_on": the
                                          // hand stage read it; "none": no quick read
                                          {"quick_read", urgr::quickReadName(r.hand_quick_read)}}
                                   : json(nullptr);
      // The user's keypoints (frame pixels) and the arm the pose reads as gesturing; null without a pose.
      if (r.pose.empty()) {
        out["pose"] = nullptr;
      } else {
        out["pose"] = json::array();
        for (const urgr::Keypoint& k : r.pose.keypoints) {
          out["pose"].push_back({{"name", k.name}, {"x", finiteOrNull(k.point.x)}, {"y", finiteOrNull(k.point.y)},
                                 {"score", k.score}});
        }
      }
      out["arm"] = r.arm.empty() ? json(nullptr) : json(r.arm);
      // The gesturing hand's 21 landmarks (frame pixels) where the hand was near enough; else null.
      if (r.hand_landmarks.empty()) {
        out["hand_landmarks"] = nullptr;
      } else {
        json points = json::array();
        for (const urgr::Keypoint& k : r.hand_landmarks.points) {
          points.push_back({{"name", k.name}, {"x", finiteOrNull(k.point.x)}, {"y", finiteOrNull(k.point.y)}});
        }
        out["hand_landmarks"] = {{"presence", r.hand_landmarks.presence}, {"points", points}};
      }
      out["ms"] = {{"pose", r.ms.pose}, {"hand_landmarks", r.ms.hand_landmarks}, {"detect", r.ms.detect}, {"crop", r.ms.crop}, {"enhance", r.ms.enhance},
                   {"locate_hand", r.ms.locate_hand}, {"classify", r.ms.classify}, {"total", r.ms.total}};
      std::cout << out.dump() << std::endl;
      if (!annotate_dir.empty()) {
        cv::Mat drawn = image.clone();
        urgr::drawRecognition(drawn, r, 0);
        cv::imwrite((fs::path(annotate_dir) / fs::path(path).stem()).string() + ".png", drawn);
      }
    } catch (const std::exception& e) {
      std::cerr << "urgr_image: " << path << ": " << e.what() << "\n";
      status = 1;
    }
  }
  return status;
}
