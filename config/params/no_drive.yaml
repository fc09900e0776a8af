# "No-drive" condition (exo_control no_drive_node): zero torque (spec/wecc.md §5.2). The simulator removes rotor
# inertia and friction for this condition; the node only publishes the zero command on every joint_states sample.
no_drive_node:
  ros__parameters:
    stale_timeout: 0.05
    use_desired: false       # no input but joint_states is needed
    diagnostics_period: 1.0
