"""Simulator of the exoskeleton, the human and the FES muscles that replaces the hardware behind the same topics."""
