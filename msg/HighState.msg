# Go1 high-level state, field for field the unitree_legged_msgs/HighState of unitree_legged_sdk 3.8
# (unitree_ros_to_real v3.8), so that a bridge is a plain field copy. go1_sim_node publishes it on
# high_state; fields the simulator does not model are zero.
uint8[2] head
uint8 levelFlag
uint8 frameReserve

uint32[2] SN
uint32[2] version
uint16 bandWidth
IMU imu
MotorState[20] motorState
BmsState bms
int16[4] footForce
int16[4] footForceEst
uint8 mode
float32 progress
uint8 gaitType                # 0 idle, 1 trot, 2 trot running, 3 climb stair, 4 trot obstacle
float32 footRaiseHeight       # m
float32[3] position           # m, own odometry in the inertial frame (drifts on the real robot)
float32 bodyHeight            # m
float32[3] velocity           # m/s: forward, sideways, and vertical in the body frame
float32 yawSpeed              # rad/s, body frame
float32[4] rangeObstacle
Cartesian[4] footPosition2Body
Cartesian[4] footSpeed2Body
uint8[40] wirelessRemote
uint32 reserve

uint32 crc
