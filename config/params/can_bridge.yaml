# CANopen bridge to the exoskeleton's four CiA 402 drives (exo_hw_can can_bridge_node). Defaults for the real
# device: SocketCAN can0 at 1 Mbit/s, 500 Hz SYNC (CORC), node id = joint index + 1 (spec/wecc.md §1.3).
# Budget of this map (printed at start-up): 72 % of 1 Mbit/s at 500 Hz + heartbeats; above bus_load_ceiling the
# bridge refuses to start.
can_bridge:
  ros__parameters:
    interface: socketcan            # socketcan | virtual | serial | serial_fast (socket://127.0.0.1:PORT relay)
    channel: can0
    bitrate: 1000000                # [bit/s] set the same on the interface: ip link set can0 type can bitrate 1000000
    rate: 500.0                     # [Hz] SYNC and control rate
    drive_eds: ""                   # "" = $(find-pkg-share exo_config)/eds/exo_drive.eds; use the vendor's DCF here
    joints: [left_hip, left_knee, right_hip, right_knee]
    node_ids: [1, 2, 3, 4]          # CORC: joint index + 1
    counts_per_rev: [8192.0, 8192.0, 8192.0, 8192.0]   # motor encoder counts / motor revolution
    gear_ratio: [122.5, 122.5, 122.5, 122.5]           # WECC spec §1.1
    velocity_unit: [0.1, 0.1, 0.1, 0.1]                # counts/s per unit of 0x606C (Copley: 0.1 counts/s)
    rated_torque: [0.289, 0.289, 0.289, 0.289]         # [Nm] motor side; read back from 0x6076 at start-up
    gauge_scale: [0.01, 0.01, 0.01, 0.01]              # [Nm] link side per unit of the strain gauge 0x2100
    direction: [1, 1, 1, 1]                            # +1/-1 per joint (mirror-mounted drives: -1)
    offset: [0.0, 0.0, 0.0, 0.0]                       # [rad] link angle at encoder zero
    tpdo1: [position, statusword, torque]              # 8 bytes
    tpdo2: [velocity, link_torque]                     # 6 bytes
    rpdo1: [target_torque, controlword]                # 4 bytes
    hub_node_id: 0                  # the X2's IMU and force plates are not on CAN: 0 = no sensor hub on the bus
    hub_eds: ""
    hub_tpdo1: [pitch, pitch_rate]
    hub_tpdo2: [left_fx, left_fy, right_fx, right_fy]
    hub_every: 2                    # hub TPDOs every 2nd SYNC (keeps 500 Hz under the ceiling)
    heartbeat_period: 0.05          # [s] producer heartbeat (0x1017) of every node
    heartbeat_timeout: 0.15         # [s] consumer: no heartbeat for this long -> fault
    max_missed_cycles: 2            # SYNCs in a row a drive leaves unanswered while another drive answers -> lost
    max_stalled_cycles: 10          # SYNCs in a row no drive answers (bus / receive path stalled) -> all lost
    response_wait: 0.5              # [periods] a tick waits this long at most for late answers
    bus_load_ceiling: 0.8
    torque_limit: [80.0, 80.0, 80.0, 80.0]     # [Nm] (WECC §1.1 peak)
    power_limit: [100.0, 100.0, 100.0, 100.0]  # [W] (WECC (26))
    velocity_limit: [3.0, 3.0, 3.0, 3.0]       # [rad/s] (WECC (27); hardware peak 3.2)
    velocity_damping: 5.0
    command_timeout: 0.05           # [s] stale command -> zero torque on that joint
    quick_stop_delay: 0.2           # [s] still stale -> quick stop of all drives (latched, needs safety/reset)
    status_rate: 50.0
    diagnostics_rate: 2.0
