"""Diagnostics bookkeeping shared by the exo_estimation nodes: the current status, published at once when it
changes and every ``period`` otherwise (DiagnosticArray on ``diagnostics``)."""

from __future__ import annotations

import time
from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from exo_estimation.nodes.msg_io import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, diagnostics_msg


class Health:
    """Status of one node: OK, or a reason why its output is withheld/invalid."""

    def __init__(self, node: Node, name: str, period: float):
        self.node = node
        self.name = name
        self.pub = node.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.level = LEVEL_WARN
        self.message = "waiting for input"
        self.counts: dict[str, int] = {"published": 0, "bad": 0}
        self.compute = deque(maxlen=2000)  # [s] per-sample compute time
        self.extra: dict[str, object] = {}
        node.create_timer(period, self.publish)

    def ok(self) -> None:
        self.counts["published"] += 1
        if self.level != LEVEL_OK:
            self.level, self.message = LEVEL_OK, "ok"
            self.publish()

    def bad(self, reason: str, level: int = LEVEL_ERROR) -> None:
        self.counts["bad"] += 1
        if self.level != level or self.message != reason:
            self.level, self.message = level, reason
            self.node.get_logger().warning(f"{self.name}: {reason}", throttle_duration_sec=1.0)
            self.publish()

    def waiting(self, reason: str) -> None:
        """No output for a while (the timer found an input missing): WARN unless already in error."""
        if self.level == LEVEL_OK or (self.level == LEVEL_WARN and self.message != reason):
            self.level, self.message = LEVEL_WARN, reason
            self.publish()

    def publish(self) -> None:
        comp = np.array(self.compute) * 1e6 if self.compute else np.zeros(1)
        values: dict[str, object] = dict(self.counts)
        values.update({"compute_us_median": f"{np.median(comp):.0f}",
                       "compute_us_p99": f"{np.percentile(comp, 99):.0f}"})
        values.update(self.extra)
        self.pub.publish(diagnostics_msg(self.node.get_clock().now().to_msg(), self.name, self.level, self.message,
                                         values))


def now() -> float:
    return time.monotonic()
