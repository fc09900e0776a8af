"""Pure-Python core of exo_control (no rclpy import): the math and the state."""
