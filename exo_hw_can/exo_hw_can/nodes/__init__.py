"""Thin rclpy nodes of exo_hw_can: convert messages, declare parameters, time the loop."""
