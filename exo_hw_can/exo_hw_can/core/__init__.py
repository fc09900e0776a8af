"""Pure-Python core of exo_hw_can (no rclpy import): the math and the state."""
