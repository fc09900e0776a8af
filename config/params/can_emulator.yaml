# Emulated drive network (exo_hw_can drive_emulator): four CiA 402 drives + the sensor hub behind a loopback TCP
# relay; the bridge connects with interface serial, channel socket://127.0.0.1:<port>.
drive_emulator:
  ros__parameters:
    port: 29536
    rate: 333.33                    # nominal SYNC rate: the plant's step (ExoSim supports 333.33, 500, 1000 Hz)
    node_ids: [1, 2, 3, 4]
    hub_node_id: 10
    plant: auto                     # auto: exo_sim's ExoSim when available, else the per-joint model
    counts_per_rev: 8192.0
    gear_ratio: 122.5
    velocity_unit: 0.1
    rated_torque: 0.289
    gauge_scale: 0.01
