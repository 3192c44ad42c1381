# urgr behaviour layer: what each recognized gesture makes the robot do, and the safety timings.
# launch/behavior.launch loads it onto the parameter server in behavior_node's private namespace
# (rosparam get /behavior_node/rate_hz); every key is documented in docs/PARAMETERS.md.
# Omitted keys keep these defaults; an unknown key or an out-of-range value stops the node at start
# with a message naming it.

rate_hz: 50                 # command (high_cmd / cmd_vel) and behavior/state stream rate (1..500)
start_enabled: false        # true only for demos: otherwise call the behavior/enable service
gesture_timeout_s: 0.5      # no urgr/gesture for this long: zero velocity, stand
max_gesture_age_s: 0.5      # a gesture whose frame stamp is older than this (ROS time) counts as none
max_future_stamp_s: 0.1     # ... or stamped further than this ahead of ROS time (clock skew)

recognition:
  confidence_threshold: 0.8 # a frame counts only with at least this confidence
  agreement_k: 4            # a gesture is stable when k of the last n frames agree (k > n/2)
  agreement_n: 5
  release_frames: 3         # frames without a gesture before it can trigger again
  require_onset: false      # true: a gesture acts for a user only once they were read without it
                            # (never on one read from the first look; docs/PARAMETERS.md)

user:                       # what a gesture message may say about where the user is; outside it: a fault
  max_range_m: 40.0         # the recognizer finds people to ~28 m (a short person reads ~20 % farther)
  max_bearing_rad: 1.5708   # |bearing| from the optical axis: a forward camera sees nobody behind it

posture:
  lie_down_time_s: 2.0      # mode 5 (stand down) streamed this long before the robot counts as lying
  stand_up_time_s: 2.0      # mode 6 (stand up) streamed this long before any motion starts

robot:
  adapter: go1              # go1 (high_cmd + cmd_vel) | cmd_vel (a generic base: cmd_vel only)
  go1:                      # the Go1 adapter's parameters (its speed and tilt limits are the SDK's)
    gait_type: 1            # 1 trot, 2 trot running, 3 climb stair, 4 trot obstacle
    body_height: 0.0        # m, delta to the Go1 default (-0.13..0.03)
    foot_raise_height: 0.0  # m, delta to the Go1 default
  cmd_vel:                  # the cmd_vel adapter's limits: every Twist is clamped to them
    max_vx_mps: 1.0         # |linear.x|
    max_vy_mps: 1.0         # |linear.y|; 0 for a base that cannot move sideways (then no side_step)
    max_yaw_rate: 2.0       # |angular.z|, rad/s

# The paper's responses (section 4.8). behavior: keep | halt | side_step | tilt | lie_down | approach
gestures:
  none:
    behavior: keep          # NONE keeps the current behaviour
  pointing:
    behavior: side_step     # sideways toward the side the user points to (the user's left = robot's right)
    speed_mps: 0.3          # Go1: 0.2..1.0 (it does not move below 0.2)
    duration_s: 2.0
    unknown_arm: robot_left # robot_left | robot_right | ignore, when the pointing arm is unknown
  thumbs_up:
    behavior: tilt          # stand still with a pitch (Go1: force stand)
    pitch_rad: 0.3          # Go1: -0.75..0.75
    hold_s: 2.0
  thumbs_down:
    behavior: lie_down      # Go1 mode 5; the next motion first stands up (mode 6)
  stop:
    behavior: halt          # must stay halt
  beckoning:
    behavior: approach      # walk toward the user, turning to keep them centred
    speed_mps: 0.5          # Go1: 0.2..1.5
    standoff_m: 2.0         # stop when the estimated distance is at most this, or is only an upper
                            # bound (the user's box cut by the image's top or bottom edge)
    yaw_gain: 1.0           # yaw rate = yaw_gain * bearing (rad/s per rad)
    max_yaw_speed: 1.0      # rad/s (at most the robot's: Go1 4.0, 0.7 in the stair gait)
    max_duration_s: 30.0    # an approach never lasts longer
