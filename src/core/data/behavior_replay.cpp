#include "urgr/data/behavior_replay.hpp"

#include "urgr/behavior/behavior.hpp"

namespace urgr {

BehaviorReplay replayBehavior(const std::vector<FrameOutcome>& frames, const RecognitionParams& params) {
  BehaviorReplay replay;
  GestureFilter filter(params);
  // The filter answers k frames after a gesture starts, so its answer to a gesture may land in the
  // first frames after it ended: a trigger within agreement_n frames of the end of a span of the
  // same gesture is that span's, not an action on NONE.
  const long late_window = params.agreement_n;
  bool in_span = false, span_right = false;
  Gesture span_gesture = Gesture::None;
  long since_span_end = late_window + 1;
  for (const FrameOutcome& frame : frames) {
    if (in_span && frame.truth != span_gesture) {  // the span ends before this frame
      if (span_right) ++replay.spans_with_right_trigger;
      in_span = false;
      since_span_end = 0;
    }
    if (frame.truth != Gesture::None && !in_span) {
      in_span = true;
      span_right = false;
      span_gesture = frame.truth;
      ++replay.gesture_spans;
    }
    if (!in_span) ++since_span_end;
    if (frame.dropped) continue;
    ++replay.frames;
    // A frame without a user or a classification reaches the node as NONE with confidence 0.
    const bool scored = frame.user_found && frame.classified;
    const auto fired = filter.push(scored ? frame.predicted : Gesture::None, scored ? frame.confidence : 0.0,
                                   frame.user_id);
    if (!fired) continue;
    ++replay.triggered[static_cast<std::size_t>(gestureId(frame.truth))][static_cast<std::size_t>(gestureId(*fired))];
    if (*fired == Gesture::None) continue;
    ++replay.triggers;
    const bool late_for_last_span = frame.truth == Gesture::None && since_span_end <= late_window &&
                                    *fired == span_gesture;
    if (*fired == frame.truth) {
      ++replay.right;
      span_right = true;
    } else if (late_for_last_span) {
      ++replay.right;
      ++replay.spans_with_right_trigger;  // its span was closed without one
      since_span_end = late_window + 1;   // at most once
    } else if (frame.truth == Gesture::None) {
      ++replay.on_none;
    } else {
      ++replay.wrong_gesture;
    }
  }
  if (in_span && span_right) ++replay.spans_with_right_trigger;
  return replay;
}

}  // namespace urgr
