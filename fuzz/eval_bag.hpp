// The urgr_eval fuzz input: the fuzzer's bytes are a recipe for a rosbag (images of any size,
// encoding, step and data length, compressed images of any bytes, labels with any gesture id and
// stamp, camera_info with any numbers, messages of the wrong type), which is then written, cut short
// at a fuzzed offset and has some bytes overwritten: a bag with truncated or missing messages.
// Used by fuzz/fuzz_eval_bag.cpp (urgr_eval's main in-process) and by test/test_fuzz_regressions.cpp
// (the urgr_eval binary on the same bag).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace urgr_fuzz {

/// Writes the bag described by `data` to `path` (replacing it).
void writeFuzzBag(const std::uint8_t* data, std::size_t size, const std::string& path);

/// urgr_eval's arguments (without argv[0]) for evaluating `bag` into `out_dir`: only the colour
/// classifier of the evaluation tests (fast, so the bag reader gets the executions; the recognizer
/// target covers the nets), no plots.
std::vector<std::string> evalArguments(const std::string& bag, const std::string& out_dir,
                                       const std::string& eval_models);

}  // namespace urgr_fuzz
