# Behaviour config of scripts/fault_tests.py: the shipped config/behavior.yaml with motion enabled at
# start and a 60 s side step, so that the robot is still walking when a fault is injected.
# urgr behaviour layer: what each recognized gesture makes the Go1 do, and the safety timings.
# Loaded onto behavior_node's private namespace by scripts/fault_tests.py; every key is documented in
# docs/PARAMETERS.md.
# Omitted keys keep these defaults; an unknown key or an out-of-range value stops the node at start
# with a message naming it.

rate_hz: 50                 # high_cmd / cmd_vel / behavior/state stream rate (1..500)
start_enabled: true         # true only for demos: otherwise call the behavior/enable service
gesture_timeout_s: 0.5      # no urgr/gesture for this long: zero velocity, stand

recognition:
  confidence_threshold: 0.8 # a frame counts only with at least this confidence
  agreement_k: 4            # a gesture is stable when k of the last n frames agree (k > n/2)
  agreement_n: 5
  release_frames: 3         # frames without a gesture before it can trigger again

posture:
  lie_down_time_s: 2.0      # mode 5 (stand down) streamed this long before the robot counts as lying
  stand_up_time_s: 2.0      # mode 6 (stand up) streamed this long before any motion starts

robot:
  adapter: go1
  go1:
    gait_type: 1            # 1 trot, 2 trot running, 3 climb stair, 4 trot obstacle
    body_height: 0.0        # m, delta to the Go1 default (-0.13..0.03)
    foot_raise_height: 0.0  # m, delta to the Go1 default

# The paper's responses (section 4.8). behavior: keep | halt | side_step | tilt | lie_down | approach
gestures:
  none:
    behavior: keep          # NONE keeps the current behaviour
  pointing:
    behavior: side_step     # sideways toward the side the user points to (the user's left = robot's right)
    speed_mps: 0.3          # 0.2..1.0 (the Go1 does not move below 0.2)
    duration_s: 60.0
    unknown_arm: robot_left # robot_left | robot_right | ignore, when the pointing arm is unknown
  thumbs_up:
    behavior: tilt          # force stand with a pitch
    pitch_rad: 0.3          # -0.75..0.75
    hold_s: 2.0
  thumbs_down:
    behavior: lie_down      # mode 5; the next motion first stands up (mode 6)
  stop:
    behavior: halt          # must stay halt
  beckoning:
    behavior: approach      # walk toward the user, turning to keep them centred
    speed_mps: 0.5          # 0.2..1.5
    standoff_m: 2.0         # stop when the estimated distance is at most this
    yaw_gain: 1.0           # yawSpeed = yaw_gain * bearing (rad/s per rad)
    max_yaw_speed: 1.0      # rad/s (Go1: 4.0, 0.7 in the stair gait)
    max_duration_s: 30.0    # an approach never lasts longer
