"""Thin rclpy nodes of exo_estimation: convert messages, declare parameters, time the loop."""
