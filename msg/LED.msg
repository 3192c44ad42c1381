# Go1 (unitree_legged_sdk 3.8) LED colour, as in unitree_legged_msgs.
uint8 r
uint8 g
uint8 b
