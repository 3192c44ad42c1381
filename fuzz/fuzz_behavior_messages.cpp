// libFuzzer target: a stream of gesture messages -> checkGestureMessage and the state machine.
#include "core_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  urgr_fuzz::fuzzBehaviorMessages(data, size);
  return 0;
}
