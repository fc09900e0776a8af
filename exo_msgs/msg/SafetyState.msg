# State of the safety chain of a node at the last hop (simulator, CAN bridge, stimulator allocator).
std_msgs/Header header
uint8 OK=0                  # commands are passed through (after limiting)
uint8 LIMITING=1            # commands are being clamped (torque/power/velocity/pulse width)
uint8 SAFE_STATE=2          # outputs held at the safe state (zero torque / damping, stimulation off)
uint8 ESTOP=3               # latched e-stop: safe state until an explicit reset
uint8 level
bool estop_latched
string[] reasons            # why (e.g. "stale command left_hip 0.052 s", "NaN in joint_torque_cmd")
