"""``play``: republish a rosbag2 (MCAP) bag with its original timing, as the exact recorded CDR bytes.

    ros2 run exo_tools play --ros-args -p bag:=results/bags/trial1 -p rate:=2.0 -p clock:=true \\
        -p topics:="[/joint_states]" -p remap:="['/joint_states:=/replay/joint_states']"

Each topic is published with the QoS it was recorded with (its publishers' offered profiles), so a node
subscribed to it cannot tell the replay from the live graph. ``clock:=true`` publishes /clock from bag time (and
then does not replay a recorded /clock). Remapping also works with the usual ``--ros-args -r from:=to``.
A topic whose type cannot be imported is an error (exit 3) unless ``skip_unknown_types:=true``: replaying a graph
without one of its topics silently would not be the graph that was recorded. A damaged bag ends with exit 4.
"""

from __future__ import annotations

import sys
import threading
import time

import rclpy
from builtin_interfaces.msg import Time
from exo_common.node_util import declare
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from exo_tools.core.bag import BagError, adapt_qos, bag_summary, read_bag_raw
from exo_tools.nodes._util import NodeExit, import_msg_type, init_or_explain, qos_to_rclpy


def _abs(name: str) -> str:
    return name if name.startswith("/") else "/" + name


class Player(Node):
    def __init__(self) -> None:
        super().__init__("player")
        self.bag = declare(self, "bag", "", "bag directory to play", read_only=True)
        self.rate = declare(self, "rate", 1.0, "playback speed factor", lo=0.01, hi=100.0)
        topics = declare(self, "topics", Parameter.Type.STRING_ARRAY, "topics to play (default: all)") or []
        remaps = declare(self, "remap", Parameter.Type.STRING_ARRAY, "topic remaps, each 'from:=to'") or []
        self.clock = declare(self, "clock", False, "publish /clock from bag time")
        self.clock_hz = declare(self, "clock_hz", 100.0, "/clock publish rate (Hz)", lo=1.0, hi=1000.0)
        self.loop = declare(self, "loop", False, "play again from the start when done")
        self.start_delay = declare(self, "start_delay", 0.5, "wait after creating the publishers (s), so that "
                                   "discovery completes before the first message", lo=0.0, hi=60.0)
        self.wait_subs = declare(self, "wait_for_subscribers", 0, "before playing, wait until every topic has "
                                 "this many subscribers", lo=0, hi=1000)
        self.wait_timeout = declare(self, "wait_timeout", 10.0, "longest wait for subscribers (s)", lo=0.0, hi=3600.0)
        self.qos_depth = declare(self, "qos_depth", 10, "publisher depth where the bag does not record one",
                                 lo=1, hi=100000)
        skip_unknown = declare(self, "skip_unknown_types", False, "skip topics whose type cannot be imported "
                               "(warning) instead of failing")
        self.exit_code = 0
        self.done = False
        if not self.bag:
            raise NodeExit("parameter 'bag' is required: -p bag:=<bag directory>")
        try:
            self.summary = bag_summary(self.bag)
        except BagError as exc:
            raise NodeExit(str(exc), 4) from None
        remap = {}
        for item in remaps:
            if ":=" not in item:
                raise NodeExit(f"parameter 'remap': {item!r} is not of the form from:=to")
            a, b = item.split(":=", 1)
            remap[_abs(a)] = _abs(b)
        present = {t.topic: t for t in self.summary.topics}
        selected = [_abs(t) for t in topics] if topics else sorted(present)
        missing = [t for t in selected if t not in present]
        if missing:
            raise NodeExit(f"bag {self.bag} has no topic {', '.join(missing)} (has: {', '.join(sorted(present))})")
        if self.clock and "/clock" in selected:
            self.get_logger().info("clock:=true: the recorded /clock is not replayed")
            selected.remove("/clock")
        self.pubs = {}
        for topic in selected:
            info = present[topic]
            try:
                cls = import_msg_type(info.msgtype)
            except ImportError as exc:
                if skip_unknown:
                    self.get_logger().warning(f"skipping {topic}: {exc}")
                    continue
                raise NodeExit(f"bag {self.bag}, topic {topic}: {exc} (skip_unknown_types:=true plays the rest)",
                               3) from None
            profiles = list(info.qos)
            recorded = profiles[0] if len(profiles) == 1 else adapt_qos(profiles)
            # discovery does not carry history/depth (stored as unknown/0): then keep the last `qos_depth`
            qos = qos_to_rclpy(recorded, depth=recorded.depth if recorded.depth > 0 else self.qos_depth)
            self.pubs[topic] = self.create_publisher(cls, remap.get(topic, topic), qos)
        if not self.pubs:
            raise NodeExit(f"bag {self.bag}: no topic left to play")
        self.clock_pub = self.create_publisher(Clock, "/clock", QoSProfile(depth=1)) if self.clock else None
        self.stop = threading.Event()
        self.played = 0
        self.get_logger().info(f"playing {self.bag}: {len(self.pubs)} topic(s), "
                               f"{sum(present[t].count for t in self.pubs)} messages, "
                               f"{self.summary.duration_ns / 1e9:.2f} s at rate {self.rate:g}")
        for topic, pub in self.pubs.items():
            self.get_logger().info(f"  {topic} -> {pub.topic_name} ({pub.qos_profile.reliability.name.lower()})")

    # ------------------------------------------------------------------ playback (main thread)
    def _wait(self, seconds: float) -> bool:
        """Sleep, publishing /clock meanwhile; False when asked to stop."""
        end = time.monotonic() + seconds
        while not self.stop.is_set() and rclpy.ok(context=self.context):
            now = time.monotonic()
            if now >= end:
                return True
            step = end - now
            if self.clock_pub is not None:
                step = min(step, max(0.0, self._next_clock - now))
                if now >= self._next_clock:
                    self._publish_clock(now)
                    continue
            self.stop.wait(min(step, 0.1))
        return False

    def _publish_clock(self, now: float) -> None:
        t = self._t0 + max(0, int((now - self._start) * self.rate * 1e9))  # held at the bag start until playing
        self.clock_pub.publish(Clock(clock=Time(sec=t // 10**9, nanosec=t % 10**9)))
        self._next_clock = now + 1.0 / self.clock_hz

    def _wait_for_subscribers(self) -> None:
        if not self.wait_subs:
            return
        deadline = time.monotonic() + self.wait_timeout
        while time.monotonic() < deadline and not self.stop.is_set():
            short = [t for t, p in self.pubs.items() if p.get_subscription_count() < self.wait_subs]
            if not short:
                return
            self.stop.wait(0.05)
        self.get_logger().warning(f"still fewer than {self.wait_subs} subscriber(s) after {self.wait_timeout} s; "
                                  "playing anyway")

    def play(self) -> int:
        self._wait_for_subscribers()
        self._next_clock = 0.0
        self._t0 = self.summary.start_ns
        self._start = time.monotonic() + self.start_delay
        if not self._wait(self.start_delay):
            return self.exit_code
        while True:
            t_wall = time.monotonic()
            self._start = t_wall
            self._next_clock = t_wall
            n = 0
            try:
                for m in read_bag_raw(self.bag, list(self.pubs)):
                    if not self._wait((m.t_ns - self._t0) / 1e9 / self.rate - (time.monotonic() - self._start)):
                        return self.exit_code
                    if self.clock_pub is not None:
                        self._publish_clock(time.monotonic())
                    self.pubs[m.topic].publish(m.data)
                    n += 1
            except BagError as exc:
                self.get_logger().error(f"{exc} (after {n} messages)")
                self.exit_code = 4
                return self.exit_code
            self.played += n
            self.get_logger().info(f"played {n} messages in {time.monotonic() - t_wall:.2f} s")
            if not self.loop:
                return self.exit_code


def main(args: list[str] | None = None) -> None:
    if not init_or_explain(args):
        sys.exit(2)
    node = None
    code = 0
    spin = None
    executor = None
    try:
        node = Player()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spin = threading.Thread(target=executor.spin, name="player-spin", daemon=True)
        spin.start()
        code = node.play()
    except NodeExit as exc:
        print(f"[error] {exc}", file=sys.stderr, flush=True)
        code = exc.code
    except (KeyboardInterrupt, ExternalShutdownException):
        code = node.exit_code if node is not None else 0
    except Exception as exc:
        from exo_common.node_util import ParameterError

        if not isinstance(exc, ParameterError):
            raise
        print(f"[error] {exc}", file=sys.stderr, flush=True)
        code = 2
    finally:
        if node is not None:
            node.stop.set()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if spin is not None:
            spin.join(timeout=2.0)
        if node is not None:
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except Exception:
            pass
    sys.exit(code)


if __name__ == "__main__":
    main()
