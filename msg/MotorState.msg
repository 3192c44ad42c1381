# Go1 (unitree_legged_sdk 3.8) motor state, as in unitree_legged_msgs.
uint8 mode
float32 q
float32 dq
float32 ddq
float32 tauEst
float32 q_raw
float32 dq_raw
float32 ddq_raw
int8 temperature
uint32[2] reserve
