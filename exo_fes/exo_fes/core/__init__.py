"""Pure-Python core of exo_fes (no rclpy import): the math and the state."""
