#include "urgr/common/gesture.hpp"

#include <algorithm>
#include <cctype>

namespace urgr {

std::string_view gestureName(Gesture gesture) {
  return kGestureNames.at(static_cast<std::size_t>(gesture));
}

std::optional<Gesture> gestureFromName(std::string_view name) {
  std::string normalised(name);
  std::transform(normalised.begin(), normalised.end(), normalised.begin(), [](unsigned char c) {
    return c == '-' ? '_' : static_cast<char>(std::tolower(c));
  });
  for (std::size_t i = 0; i < kGestureNames.size(); ++i) {
    if (kGestureNames[i] == normalised) return kAllGestures[i];
  }
  return std::nullopt;
}

std::optional<Gesture> gestureFromId(int id) {
  if (id < 0 || id >= static_cast<int>(kGestureCount)) return std::nullopt;
  return kAllGestures[static_cast<std::size_t>(id)];
}

std::string gestureNameList() {
  std::string list;
  for (std::string_view name : kGestureNames) {
    if (!list.empty()) list += ", ";
    list += name;
  }
  return list;
}

}  // namespace urgr
