// Reads typed values off a fuzzer's byte string. Shared by the libFuzzer targets and by
// test/test_fuzz_regressions.cpp, so a committed crash input means the same thing in both places.
// (libFuzzer's FuzzedDataProvider is not used because the gtest is built by g++ without clang.)
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace urgr_fuzz {

class FuzzInput {
 public:
  FuzzInput(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  std::size_t remaining() const { return size_ - offset_; }

  /// The next sizeof(T) bytes as a T, zero-padded once the input runs out.
  template <typename T>
  T take() {
    T value{};
    const std::size_t n = std::min(sizeof(T), remaining());
    if (n > 0) std::memcpy(&value, data_ + offset_, n);
    offset_ += n;
    return value;
  }

  /// An integer in [low, high].
  long long takeInRange(long long low, long long high) {
    const auto raw = take<std::uint32_t>();
    return low + static_cast<long long>(raw % static_cast<std::uint64_t>(high - low + 1));
  }

  bool takeBool() { return (take<std::uint8_t>() & 1) != 0; }

  /// A string of up to `max_length` bytes (length byte first).
  std::string takeString(std::size_t max_length) {
    const std::size_t length = std::min<std::size_t>(take<std::uint8_t>(), max_length);
    return takeBytes(length);
  }

  std::string takeBytes(std::size_t length) {
    const std::size_t n = std::min(length, remaining());
    std::string out(reinterpret_cast<const char*>(data_ + offset_), n);
    offset_ += n;
    return out;
  }

  /// Whatever is left.
  std::string takeRest() { return takeBytes(remaining()); }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
};

}  // namespace urgr_fuzz
