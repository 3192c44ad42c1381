# Go1 (unitree_legged_sdk 3.8) IMU state, as in unitree_legged_msgs.
float32[4] quaternion         # normalized, (w, x, y, z)
float32[3] gyroscope          # rad/s
float32[3] accelerometer      # m/s^2
float32[3] rpy                # rad, roll pitch yaw
int8 temperature
