"""Thin rclpy nodes of exo_sim: convert messages, declare parameters, time the loop."""
