"""Gait-state machine, whole-exoskeleton interaction-torque estimator and exoskeleton model (WECC)."""
