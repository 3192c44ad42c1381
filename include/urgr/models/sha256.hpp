// SHA-256 (FIPS 180-4), for checking a model file against the hash its sidecar records.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace urgr {

/// The SHA-256 of `size` bytes, as 64 lower-case hex digits.
std::string sha256Hex(const void* data, std::size_t size);
inline std::string sha256Hex(std::string_view bytes) { return sha256Hex(bytes.data(), bytes.size()); }

}  // namespace urgr
