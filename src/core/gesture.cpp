#include "urgr/gesture.hpp"

#include <algorithm>
#include <cctype>

namespace urgr {
namespace {
constexpr std::array<std::string_view, kGestureCount> kNames = {
    "none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"};
}  // namespace

std::string_view gestureName(Gesture gesture) {
  return kNames.at(static_cast<std::size_t>(gesture));
}

std::optional<Gesture> gestureFromName(std::string_view name) {
  std::string normalised(name);
  std::transform(normalised.begin(), normalised.end(), normalised.begin(), [](unsigned char c) {
    return c == '-' ? '_' : static_cast<char>(std::tolower(c));
  });
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == normalised) return kAllGestures[i];
  }
  return std::nullopt;
}

std::optional<Gesture> gestureFromId(int id) {
  if (id < 0 || id >= static_cast<int>(kGestureCount)) return std::nullopt;
  return kAllGestures[static_cast<std::size_t>(id)];
}

}  // namespace urgr
