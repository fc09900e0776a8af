"""Thin rclpy nodes of exo_control: convert messages, declare parameters, time the loop."""
