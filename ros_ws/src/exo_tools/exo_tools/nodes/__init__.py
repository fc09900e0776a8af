"""Thin rclpy nodes of exo_tools: convert messages, declare parameters, time the loop."""
