"""Pure-Python core of exo_sim (no rclpy import): the math and the state."""
