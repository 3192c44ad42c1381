// Gesture ids and names, generated from urgr/gestures.def. The numeric order is the label order of
// the paper authors' public code and of urgr/GestureStamped; models may order their outputs
// differently (their sidecar's "classes" says how), so code maps by name through this header, never
// by a copied index.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace urgr {

enum class Gesture : unsigned char {
#define URGR_GESTURE(id, name, enumerator, constant) enumerator = id,
#include "urgr/common/gestures.def"
#undef URGR_GESTURE
};

inline constexpr std::size_t kGestureCount = 0
#define URGR_GESTURE(id, name, enumerator, constant) +1
#include "urgr/common/gestures.def"
#undef URGR_GESTURE
    ;

/// All gestures in id order.
inline constexpr std::array<Gesture, kGestureCount> kAllGestures = {
#define URGR_GESTURE(id, name, enumerator, constant) Gesture::enumerator,
#include "urgr/common/gestures.def"
#undef URGR_GESTURE
};

/// The names ("none", "pointing", ...), indexed by gesture id.
inline constexpr std::array<std::string_view, kGestureCount> kGestureNames = {
#define URGR_GESTURE(id, name, enumerator, constant) #name,
#include "urgr/common/gestures.def"
#undef URGR_GESTURE
};

namespace detail {
// Indexing by id (kGestureNames, probabilities, confusion matrices) needs ids 0, 1, 2, ... in order.
constexpr bool gestureIdsCountUpFromZero() {
  for (std::size_t i = 0; i < kAllGestures.size(); ++i) {
    if (static_cast<std::size_t>(kAllGestures[i]) != i) return false;
  }
  return true;
}
}  // namespace detail
static_assert(detail::gestureIdsCountUpFromZero(), "urgr/gestures.def: ids must count up from 0 in line order");

/// The gesture's lower-case name, as in gestures.def.
std::string_view gestureName(Gesture gesture);

/// Inverse of gestureName(); also accepts upper case and '-' for '_'. Empty when unknown.
std::optional<Gesture> gestureFromName(std::string_view name);

/// The gesture with this numeric id, or empty when the id is out of range.
std::optional<Gesture> gestureFromId(int id);

/// "none, pointing, ..." in id order, for messages that list what is accepted.
std::string gestureNameList();

inline int gestureId(Gesture gesture) { return static_cast<int>(gesture); }

}  // namespace urgr
