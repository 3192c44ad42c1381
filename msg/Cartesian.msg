# Go1 (unitree_legged_sdk 3.8) 3-vector, as in unitree_legged_msgs.
float32 x
float32 y
float32 z
