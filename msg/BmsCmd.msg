# Go1 (unitree_legged_sdk 3.8) battery management command, as in unitree_legged_msgs.
uint8 off
uint8[3] reserve
