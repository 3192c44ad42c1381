// Replays every committed fuzz input (fuzz/regressions/<target>/: inputs that once crashed or broke an
// invariant; fuzz/corpus/<target>/: the seeds) through the same entry points as the libFuzzer
// targets (fuzz/core_targets.hpp, fuzz/eval_bag.hpp), so a fixed crash stays fixed in make test.
// A crash kills this binary (the test fails); any exception other than urgr::Error fails the input.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core_targets.hpp"
#include "eval_bag.hpp"

namespace {

namespace fs = std::filesystem;

const urgr_fuzz::ModelDirs kDirs{URGR_TEST_MODELS_DIR, std::string(URGR_SOURCE_DIR) + "/models"};

std::vector<fs::path> committedInputs(const std::string& target) {
  std::vector<fs::path> files;
  for (const char* kind : {"regressions", "corpus"}) {
    const fs::path dir = fs::path(URGR_SOURCE_DIR) / "fuzz" / kind / target;
    if (!fs::is_directory(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_regular_file()) files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::uint8_t> bytesOf(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

template <typename Entry>
void replayAll(const std::string& target, Entry entry) {
  const auto files = committedInputs(target);
  ASSERT_FALSE(files.empty()) << "no committed fuzz inputs for " << target << " (fuzz/corpus/" << target << ")";
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    const auto bytes = bytesOf(file);
    try {
      entry(bytes.data(), bytes.size());
    } catch (const std::exception& e) {
      ADD_FAILURE() << target << " input " << file.filename() << ": " << e.what();
    }
  }
}

TEST(FuzzRegressions, ModelSidecar) {
  replayAll("sidecar", [](const std::uint8_t* d, std::size_t n) { urgr_fuzz::fuzzSidecar(d, n, kDirs); });
}

TEST(FuzzRegressions, BehaviorYaml) { replayAll("behavior_yaml", urgr_fuzz::fuzzBehaviorYaml); }

TEST(FuzzRegressions, BehaviorMessages) { replayAll("behavior_messages", urgr_fuzz::fuzzBehaviorMessages); }

TEST(FuzzRegressions, Crop) { replayAll("crop", urgr_fuzz::fuzzCrop); }

TEST(FuzzRegressions, Recognizer) {
  replayAll("recognizer", [](const std::uint8_t* d, std::size_t n) { urgr_fuzz::fuzzRecognizer(d, n, kDirs); });
}

// The urgr_eval binary itself on each bag: it must exit 0 or 1 with a message, never crash.
TEST(FuzzRegressions, EvalBag) {
  const fs::path work = fs::temp_directory_path() / ("urgr-fuzz-regressions-" + std::to_string(::getpid()));
  fs::create_directories(work);
  replayAll("eval_bag", [&](const std::uint8_t* d, std::size_t n) {
    const std::string bag = (work / "input.bag").string();
    urgr_fuzz::writeFuzzBag(d, n, bag);
    std::string command = "'" URGR_EVAL_BINARY "'";
    for (const auto& arg : urgr_fuzz::evalArguments(bag, (work / "report").string(), URGR_EVAL_TEST_MODELS_DIR)) {
      command += " '" + arg + "'";
    }
    command += " >'" + (work / "log").string() + "' 2>&1";
    const int status = std::system(command.c_str());
    std::ifstream log(work / "log");
    const std::string output((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    ASSERT_TRUE(WIFEXITED(status)) << "urgr_eval was killed by signal " << WTERMSIG(status) << ":\n" << output;
    EXPECT_TRUE(WEXITSTATUS(status) == 0 || WEXITSTATUS(status) == 1)
        << "urgr_eval exited " << WEXITSTATUS(status) << ":\n" << output;
  });
  fs::remove_all(work);
}

}  // namespace
