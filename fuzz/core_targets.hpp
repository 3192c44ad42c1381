// The fuzzed input boundaries of the core library, one function per libFuzzer target. Each takes the
// raw fuzzer bytes, drives the real entry point (Recognizer::recognize, cropRegion/cropUser,
// ModelSidecar::parse + the model loaders, parseBehaviorConfig + the state machine, gesture
// messages through checkGestureMessage + the state machine), and lets through
// only the documented failure, urgr::Error. Anything else (another exception type, a broken
// invariant, a sanitizer report) is a finding: libFuzzer stops on it and the gtest
// test/test_fuzz_regressions.cpp replays every committed finding through these same functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace urgr_fuzz {

/// A broken invariant of an entry point (thrown, so libFuzzer and gtest both report it).
class InvariantViolation : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

/// Where the targets find ONNX models: the suite's small test models (test/tools/make_test_models.py)
/// and the shipped ones (models/, for the real person detector).
struct ModelDirs {
  std::string test_models;
  std::string shipped_models;
};

void fuzzSidecar(const std::uint8_t* data, std::size_t size, const ModelDirs& dirs);
void fuzzBehaviorYaml(const std::uint8_t* data, std::size_t size);
void fuzzBehaviorMessages(const std::uint8_t* data, std::size_t size);
void fuzzCrop(const std::uint8_t* data, std::size_t size);
void fuzzRecognizer(const std::uint8_t* data, std::size_t size, const ModelDirs& dirs);

}  // namespace urgr_fuzz
