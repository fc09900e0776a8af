"""Pure-Python core of exo_estimation (no rclpy import): the math and the state."""
