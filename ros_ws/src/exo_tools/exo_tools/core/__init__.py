"""Pure-Python core of exo_tools (no rclpy import): the math and the state."""
