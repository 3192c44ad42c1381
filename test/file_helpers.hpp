// Helpers of the tests that write files or expect an error: a scratch folder removed at the end of
// the test, whole-file reads and writes, and the message of the urgr::Error a call throws.
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>

#include "urgr/common/error.hpp"

namespace urgr_test {

/// A fresh folder under the system's temporary directory, removed with everything in it.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix = "urgr_test_") {
    path = std::filesystem::temp_directory_path() / (prefix + std::to_string(std::random_device{}()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

inline std::string readBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

inline void writeBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

/// The message of the urgr::Error `run` throws; "" when it throws none.
inline std::string errorOf(const std::function<void()>& run) {
  try {
    run();
  } catch (const urgr::Error& e) {
    return e.what();
  }
  return std::string();
}

}  // namespace urgr_test
