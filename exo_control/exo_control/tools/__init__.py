"""Command-line tools of exo_control (offline: synthesis, simulation, evaluation). No rclpy."""
