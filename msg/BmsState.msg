# Go1 (unitree_legged_sdk 3.8) battery management state, as in unitree_legged_msgs.
uint8 version_h
uint8 version_l
uint8 bms_status
uint8 SOC                     # 0-100 %
int32 current                 # mA
uint16 cycle
int8[2] BQ_NTC                # degrees Celsius
int8[2] MCU_NTC               # degrees Celsius
uint16[10] cell_vol           # mV
