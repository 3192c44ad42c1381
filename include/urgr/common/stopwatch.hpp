// Stage timings: milliseconds since a steady-clock instant (what every StageMilliseconds field holds).
#pragma once

#include <chrono>

namespace urgr {

inline double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace urgr
