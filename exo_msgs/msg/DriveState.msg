# State of one CiA 402 drive, as read back from the drive (statusword), never as commanded.
string joint                # joint it drives, e.g. left_hip
uint8 node_id               # CANopen node id
uint16 statusword           # CiA 402 0x6041 as last received
uint8 NOT_READY=0
uint8 SWITCH_ON_DISABLED=1
uint8 READY_TO_SWITCH_ON=2
uint8 SWITCHED_ON=3
uint8 OPERATION_ENABLED=4
uint8 QUICK_STOP_ACTIVE=5
uint8 FAULT_REACTION_ACTIVE=6
uint8 FAULT=7
uint8 UNKNOWN=255
uint8 cia402_state          # decoded from statusword
uint8 nmt_state             # CANopen NMT state byte from the heartbeat (0 boot, 4 stopped, 5 operational, 127 pre-op)
uint16 error_code           # last EMCY error code (0 if none)
bool fault                  # drive in FAULT, EMCY received, or heartbeat lost
float64 age                 # [s] since the last frame from this drive
