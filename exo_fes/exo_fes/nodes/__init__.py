"""Thin rclpy nodes of exo_fes: convert messages, declare parameters, time the loop."""
