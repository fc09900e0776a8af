"""exo_common: what every exo-stack package shares.

- :mod:`exo_common.joints`: joint names and order, sign conventions (pure Python).
- :mod:`exo_common.limits`: the last-hop safety limiter ``limit(command, state, limits)`` (pure Python).
- :mod:`exo_common.node_util`: rclpy helpers for thin nodes (parameters with descriptors, clean start-up/shutdown).
"""
