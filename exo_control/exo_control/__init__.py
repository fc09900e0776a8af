"""Virtual-mass QP controller (WECC) with its baselines, haptic rendering, admittance-shaping hip controller and
hip/knee tracking loops.
"""
