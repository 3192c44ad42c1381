# The behaviour layer's current state, published at its stream rate (for rviz, rqt and logs).
Header header
string state                  # e.g. "disabled", "standing", "side_step", "tilt", "lying", "approach", "halt", "fault"
string last_gesture           # last gesture that triggered a transition
string cause                  # why the last transition happened
bool motion_enabled
bool estop
float32 state_age             # seconds since the last transition
