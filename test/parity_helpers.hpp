// Helpers of the parity tests (test_nets.cpp, test_hand_stage.cpp): a net's output against the values
// training/export_onnx.py wrote into a fixture, and the hash that ties a fixture to its model.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace urgr_test {

/// The largest |got - expected| over a float tensor; infinite (and a test failure) on a size mismatch.
inline double maxAbsDiff(const cv::Mat& tensor, const std::vector<float>& expected) {
  EXPECT_EQ(tensor.total(), expected.size());
  if (tensor.total() != expected.size()) return INFINITY;
  const float* got = tensor.ptr<float>();
  double worst = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) worst = std::max(worst, std::abs(double(got[i]) - expected[i]));
  return worst;
}

/// Hex SHA-256 of a file, "" when it cannot be read. The fixture names the model it belongs to;
/// sha256sum is an implementation independent of the core's urgr::sha256Hex, which a test checks
/// against it.
inline std::string sha256Of(const std::filesystem::path& path) {
  const std::string cmd = "sha256sum '" + path.string() + "'";
  std::FILE* pipe = popen(cmd.c_str(), "r");
  char buffer[80] = {};
  const bool ok = pipe && std::fgets(buffer, sizeof buffer, pipe);
  if (pipe) pclose(pipe);
  return ok ? std::string(buffer, 64) : std::string();
}

}  // namespace urgr_test
