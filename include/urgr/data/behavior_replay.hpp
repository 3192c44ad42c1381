#pragma once
// What the behaviour layer would have done on an evaluated sequence: every frame's recognized gesture
// and confidence go through the same GestureFilter behavior_node uses (confidence threshold, k of n
// agreeing frames, release), and each gesture it lets through is scored against the frame's label.
// Per-frame accuracy counts every frame alike; this counts what could move the robot.
// Not modelled: the node's checks on message age and the gesture timeout (a recorded sequence has
// no live clock), and the robot's own state machine.

#include <vector>

#include "urgr/behavior/behavior_config.hpp"
#include "urgr/data/evaluation.hpp"

namespace urgr {

struct BehaviorReplay {
  long frames = 0;         // frames pushed (dropped frames never reach the node, so they are skipped)
  long triggers = 0;       // gestures other than NONE that the filter let through
  long right = 0;          // ... that were the frame's true gesture
  long on_none = 0;        // ... while the truth was NONE: the robot would have acted for nothing
  long wrong_gesture = 0;  // ... while the truth was another gesture
  long gesture_spans = 0;          // runs of consecutive frames of one true gesture other than NONE
  long spans_with_right_trigger = 0;  // ... in which that gesture triggered at least once
  ConfusionMatrix triggered{};     // [true][triggered], NONE triggers included (they move nothing)
};

/// Replays `frames` in order (as Evaluation::frames() keeps them: a clip's frame order).
BehaviorReplay replayBehavior(const std::vector<FrameOutcome>& frames, const RecognitionParams& params);

}  // namespace urgr
