# Link-side joint torque command to the drives (the last hop, simulator or CAN bridge, enforces the limits).
# A command may name a subset of the joints (e.g. an admittance controller on the hips only); the last hop keeps
# the latest value per joint and applies its watchdog per joint. Names: left_hip, left_knee, right_hip, right_knee.
std_msgs/Header header      # stamp = time of the sensor sample the command was computed from

string[] name               # joint names, same length as torque
float64[] torque            # [Nm] link side (after the 1:122.5 reduction); hip flexion +, knee flexion -
string source               # controller that produced it (for logs and diagnostics)
