# Status of the drive network (CAN bridge, or the simulator in the same role).
std_msgs/Header header
exo_msgs/DriveState[] drives
float64 bus_load            # [0..1] computed load of the configured cycle on the bus
float64 cycle_rate          # [Hz] configured SYNC/control rate
uint32 bus_errors           # count of bus errors since start
string bus_state            # "active", "warning", "passive", "bus_off" or "unknown"
