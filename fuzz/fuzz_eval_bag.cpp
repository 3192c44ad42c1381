// libFuzzer target: a bag with truncated, missing or malformed messages -> urgr_eval (its own main,
// compiled into this binary as urgr_eval_main by scripts/fuzz.sh). urgr_eval must answer with exit
// status 0 or 1 and a message, never crash.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "core_targets.hpp"
#include "eval_bag.hpp"

int urgr_eval_main(int argc, char** argv);

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string work = [] {
    if (std::getenv("URGR_FUZZ_EVAL_MODELS") == nullptr) {
      std::fprintf(stderr, "set URGR_FUZZ_EVAL_MODELS to a folder made by test/tools/make_colour_classifier.py\n");
      std::exit(2);
    }
    const auto dir = std::filesystem::temp_directory_path() / ("urgr-fuzz-eval-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    return dir.string();
  }();
  const std::string bag = work + "/input.bag";
  urgr_fuzz::writeFuzzBag(data, size, bag);
  std::vector<std::string> args = {"urgr_eval"};
  for (auto& a : urgr_fuzz::evalArguments(bag, work + "/report", std::getenv("URGR_FUZZ_EVAL_MODELS"))) {
    args.push_back(a);
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // urgr_eval's own report lines would drown the fuzzer's; sanitizer reports still reach stderr.
  std::ostringstream swallowed;
  auto* saved_out = std::cout.rdbuf(swallowed.rdbuf());
  auto* saved_err = std::cerr.rdbuf(swallowed.rdbuf());
  const int status = urgr_eval_main(static_cast<int>(args.size()), argv.data());
  std::cout.rdbuf(saved_out);
  std::cerr.rdbuf(saved_err);
  if (status != 0 && status != 1) {
    throw urgr_fuzz::InvariantViolation("urgr_eval exited " + std::to_string(status) + ": " + swallowed.str());
  }
  return 0;
}
