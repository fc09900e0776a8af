"""gait_state_node: the gait-state machine (exo_estimation.core.gait, WECC spec §2) as a thin rclpy node.

    ros2 run exo_estimation gait_state_node --ros-args --params-file $(exo_config)/params/gait_state.yaml

Subscribes ``foot_force/left`` and ``foot_force/right`` (geometry_msgs/WrenchStamped, SENSOR_QOS; force.x forward,
force.y up, N); publishes ``gait_state`` (exo_msgs/GaitState, SENSOR_QOS) and ``diagnostics``.

When it publishes (parameter ``sync``):
- ``exact`` (default): once per stamp, when both feet have a sample with the same stamp (the simulator and the
  bridge publish both feet in the same tick with equal stamps). The gait state carries that stamp.
- ``latest``: on every arrival, with the latest sample of the other foot if its stamp is within ``stale_timeout``;
  the gait state carries the newer of the two stamps (for sources whose feet are not sampled together).

Bad input: a foot force with NaN/inf, or a foot whose samples stop (``latest``: older than ``stale_timeout``;
``exact``: no matching stamp), gives NO gait state for that sample (consumers see their input go stale and stop
using it) and an ERROR/WARN on ``diagnostics`` saying why. A stamp that goes backwards (restarted simulation or
bag) resets the machine. Good data resumes publishing on the next sample.
"""

from __future__ import annotations

import time
from typing import Any

from exo_common.node_util import LOCKSTEP_QOS, SENSOR_QOS, ParameterError, declare, run_node
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from exo_estimation.core.gait import STATE_NAMES, GaitInputError, GaitParams, GaitStateMachine
from exo_estimation.nodes.health import Health
from exo_estimation.nodes.msg_io import check_message_constants, foot_force, gait_msg, stamp_seconds
from exo_msgs.msg import GaitState

NODE_NAME = "gait_state_node"


def declare_gait_params(node: Node) -> GaitParams:
    d = GaitParams()
    values = dict(
        threshold_mode=declare(node, "threshold_mode", d.threshold_mode,
                               "contact test: 'ratio' (F_j / (F_l + F_r) > r_lim) or 'absolute' (F_j > f_lim)",
                               choices=("ratio", "absolute"), read_only=True),
        r_lim=declare(node, "r_lim", d.r_lim, "ratio threshold of the total vertical force (spec §2: 0.10)",
                      lo=0.0, hi=0.5, read_only=True),
        f_lim=declare(node, "f_lim", d.f_lim, "[N] absolute per-foot threshold (threshold_mode absolute)",
                      lo=0.0, hi=5000.0, read_only=True),
        flight_floor=declare(node, "flight_floor", d.flight_floor,
                             "[N] FLIGHT if F_l + F_r is below (0.2 m_exo g = 40.6 N exo alone; ~50 N + body "
                             "weight scaling on the real device)", lo=0.0, hi=5000.0, read_only=True),
        min_dwell=declare(node, "min_dwell", d.min_dwell,
                          "[s] minimum time between state changes (paper: 150 ms)", lo=0.0, hi=10.0, read_only=True),
        alpha_rescale=declare(node, "alpha_rescale", d.alpha_rescale,
                              "spec §10 item 9: alpha_eff = clip((alpha - r_lim)/(1 - 2 r_lim), 0, 1) in DS "
                              "(off = the paper's (8))", read_only=True),
        gamma_max=declare(node, "gamma_max", d.gamma_max, "|gamma| clip of (18)", lo=0.0, hi=100.0,
                          read_only=True),
    )
    try:
        return GaitParams(**values)
    except ValueError as exc:
        raise ParameterError(str(exc)) from exc


class GaitStateNode(Node):
    """Composable: pass ``context=`` (and any other rclpy Node keyword) to run it in a shared executor."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        check_message_constants()
        self.params = declare_gait_params(self)
        self.sync = declare(self, "sync", "exact", "publish when both feet have the same stamp ('exact') or on each "
                            "arrival with the other foot's latest ('latest')", choices=("exact", "latest"),
                            read_only=True)
        input_sync = declare(self, "input_sync", "latest", "exact: simulated-time lockstep, the foot forces are "
                             "queued (exo_common.node_util.LOCKSTEP_QOS) so that no sample is dropped while the "
                             "graph waits; latest: depth 1 (wall-clock graphs, hardware)", choices=("latest", "exact"),
                             read_only=True)
        qos = LOCKSTEP_QOS if input_sync == "exact" else SENSOR_QOS
        self.stale_timeout = declare(self, "stale_timeout", 0.05, "[s] the other foot's sample is too old beyond "
                                     "this (sync latest); no output for this long is reported", lo=1e-3, hi=10.0,
                                     read_only=True)
        period = declare(self, "diagnostics_period", 1.0, "[s] period of the diagnostics summary", lo=0.05, hi=60.0,
                         read_only=True)
        self.machine = GaitStateMachine(self.params)
        self.health = Health(self, NODE_NAME, period)
        self._latest: dict[str, tuple[float, Any, Any] | None] = {"left": None, "right": None}  # stamp, value, msg
        self._done_stamp: float | None = None
        self._last_msg = None
        self._pending: dict[float, dict[str, tuple[Any, Any]]] = {}   # sync exact: stamp -> {side: (value, stamp)}
        self._last_pub = time.monotonic()
        self.pub = self.create_publisher(GaitState, "gait_state", SENSOR_QOS)
        self.create_subscription(WrenchStamped, "foot_force/left", lambda m: self._on_foot("left", m), qos)
        self.create_subscription(WrenchStamped, "foot_force/right", lambda m: self._on_foot("right", m), qos)
        self.create_timer(max(self.stale_timeout, 0.02), self._watchdog)
        self.get_logger().info(f"gait state machine ready ({self.params.threshold_mode}, dwell "
                               f"{self.params.min_dwell * 1e3:.0f} ms, sync {self.sync})")

    def _on_foot(self, side: str, msg: WrenchStamped) -> None:
        t0 = time.perf_counter()
        stamp = stamp_seconds(msg.header.stamp)
        value = foot_force(msg, side)
        self._latest[side] = (stamp, value, msg.header.stamp)
        if isinstance(value, str):
            self.health.bad(value)
            return
        if self.sync == "exact":
            # pair by stamp over the samples not yet paired: a foot may bring the next sample before the other
            # foot's sample of this one was taken (queued lockstep input); each topic arrives in order, so a pair
            # that completes makes the unpaired older stamps lost ones
            if self._done_stamp == stamp:   # the same sample again (the simulator re-sends its first sample until
                if self._last_msg is not None and side == "right":   # a command answers): the same state again
                    self.pub.publish(self._last_msg)
                return
            entry = self._pending.setdefault(stamp, {})
            entry[side] = (value, msg.header.stamp)
            if len(entry) < 2:
                if len(self._pending) > 32:
                    del self._pending[min(self._pending)]
                return
            for old in [s for s in self._pending if s < stamp]:
                del self._pending[old]
            del self._pending[stamp]
            o_side = "right" if side == "left" else "left"
            o_value, o_msg_stamp = entry[o_side]
            o_stamp = stamp
        else:
            other = self._latest["right" if side == "left" else "left"]
            if other is None:
                return
            o_stamp, o_value, o_msg_stamp = other
        if self.sync != "exact" and abs(stamp - o_stamp) > self.stale_timeout:
            self.health.bad(f"foot_force/{'right' if side == 'left' else 'left'} stale "
                            f"({(stamp - o_stamp) * 1e3:.0f} ms)")
            return
        if isinstance(o_value, str):
            self.health.bad(o_value)
            return
        left, right = (value, o_value) if side == "left" else (o_value, value)
        t, out_stamp = (stamp, msg.header.stamp) if stamp >= o_stamp else (o_stamp, o_msg_stamp)
        try:
            g = self.machine.update(t, left, right)
        except GaitInputError as exc:
            self.health.bad(str(exc))
            return
        self._done_stamp = stamp
        self._last_msg = gait_msg(g, out_stamp)
        self.pub.publish(self._last_msg)
        self._last_pub = time.monotonic()
        self.health.compute.append(time.perf_counter() - t0)
        self.health.extra["state"] = STATE_NAMES[g.state]
        self.health.ok()

    def _watchdog(self) -> None:
        idle = time.monotonic() - self._last_pub
        if idle > 2.0 * self.stale_timeout:
            missing = [s for s, v in self._latest.items() if v is None]
            why = (f"no foot_force/{missing[0]} received" if missing else
                   f"no gait state published for {idle:.2f} s (foot forces missing, stale or unmatched)")
            self.health.waiting(why)


def main(args: list[str] | None = None) -> int:
    return run_node(GaitStateNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
