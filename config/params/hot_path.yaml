# The composed hot path (exo_control hot_path): gait_state_node, estimator_node, haptic_renderer_node and one
# controller node in ONE process on one executor. Only the container's own choices are here; each composed node
# reads its usual params file (gait_state.yaml, estimator.yaml, haptic_renderer.yaml, wecc.yaml | simplified.yaml |
# no_drive.yaml), passed beside this one. Measured figures: docs/rates.md.
hot_path:
  ros__parameters:
    controller: wecc           # wecc | simplified | no_drive (simplified: also run estimator_node with mode simplified)
    executor: events           # events: rclpy.experimental.EventsExecutor | single_threaded: SingleThreadedExecutor
    intra_process: true        # composed topics delivered inside the process, outside topics through one subscription each
