// Model folders for the libFuzzer targets: URGR_FUZZ_TEST_MODELS (made by
// test/tools/make_test_models.py; scripts/fuzz.sh sets it) and the shipped models/.
#pragma once

#include <cstdio>
#include <cstdlib>

#include "core_targets.hpp"

namespace urgr_fuzz {

inline const ModelDirs& modelDirsFromEnvironment() {
  static const ModelDirs dirs = [] {
    const char* test = std::getenv("URGR_FUZZ_TEST_MODELS");
    if (test == nullptr) {
      std::fprintf(stderr, "set URGR_FUZZ_TEST_MODELS to a folder made by test/tools/make_test_models.py\n");
      std::exit(2);
    }
    return ModelDirs{test, URGR_SOURCE_DIR "/models"};
  }();
  return dirs;
}

}  // namespace urgr_fuzz
