// Gesture ids and names. The numeric order is the label order of the paper authors' public code and
// of urgr/GestureStamped; models may order their outputs differently (their sidecar's "classes"
// says how), so code maps by name through this header, never by a copied index.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>

namespace urgr {

enum class Gesture : unsigned char {
  None = 0,
  Pointing = 1,
  ThumbsDown = 2,
  ThumbsUp = 3,
  Stop = 4,
  Beckoning = 5,
};

inline constexpr std::size_t kGestureCount = 6;

/// All gestures in id order.
inline constexpr std::array<Gesture, kGestureCount> kAllGestures = {
    Gesture::None, Gesture::Pointing, Gesture::ThumbsDown,
    Gesture::ThumbsUp, Gesture::Stop, Gesture::Beckoning};

/// "none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning".
std::string_view gestureName(Gesture gesture);

/// Inverse of gestureName(); also accepts upper case and '-' for '_'. Empty when unknown.
std::optional<Gesture> gestureFromName(std::string_view name);

/// The gesture with this numeric id, or empty when the id is out of range.
std::optional<Gesture> gestureFromId(int id);

inline int gestureId(Gesture gesture) { return static_cast<int>(gesture); }

}  // namespace urgr
