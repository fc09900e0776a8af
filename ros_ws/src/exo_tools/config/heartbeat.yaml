# Defaults of the `heartbeat` smoke-test talker (exo_tools).
heartbeat:
  ros__parameters:
    rate_hz: 50.0              # publish rate of `heartbeat` (std_msgs/UInt64) and `joint_states`
    count: 0                   # ticks before exiting (0: forever)
    exit_code: 0               # exit code after `count` ticks
