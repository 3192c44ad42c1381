// libFuzzer target: frames of any size, depth and channel count -> Recognizer::recognize.
#include "fuzz_dirs.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  urgr_fuzz::fuzzRecognizer(data, size, urgr_fuzz::modelDirsFromEnvironment());
  return 0;
}
