"""``record``: record topics from their raw CDR bytes into a rosbag2 directory (MCAP storage).

    ros2 run exo_tools record --ros-args -p output:=results/bags/trial1 -p topics:="[joint_states, imu]"
    ros2 run exo_tools record --ros-args -p output:=results/bags/all -p all:=true

Topics that appear later are picked up (discovery every ``discovery_period`` s). Each topic is subscribed with a
QoS compatible with all its publishers (reliable/transient-local only if all are), and the publishers' offered
profiles are stored in the bag. Messages are stamped with the node clock at reception (``use_sim_time`` works).
SIGINT/SIGTERM close a complete bag; after a SIGKILL at most the open chunk (``chunk_bytes``/``flush_period``) is
lost and ``bag_recover <bag>`` rebuilds the rest. An existing ``output`` is an error (nothing is overwritten).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from exo_common.node_util import declare
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

from exo_tools.core.bag import BagError, BagWriter, UnknownTypeError, adapt_qos, make_typestore
from exo_tools.nodes._util import NodeExit, import_msg_type, qos_from_rclpy, qos_to_rclpy, run_until_done


class Recorder(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        self.exit_code = 0
        self.done = False
        topics = declare(self, "topics", Parameter.Type.STRING_ARRAY, "topics to record (relative names are "
                         "resolved in the node's namespace and remapped)") or []
        self.record_all = declare(self, "all", False, "record every topic discovered (except `exclude`)")
        exclude = declare(self, "exclude", ["/rosout", "/parameter_events"], "topics never recorded with all:=true")
        output = declare(self, "output", "", "bag directory to create (default: ./bag_<date>_<time>)",
                         read_only=True)
        self.discovery_period = declare(self, "discovery_period", 0.5, "topic discovery period (s)", lo=0.05, hi=10.0)
        chunk_bytes = declare(self, "chunk_bytes", 65536, "close an MCAP chunk at this size (bytes); a SIGKILL loses "
                              "at most one open chunk", lo=1024, hi=64 * 1024 * 1024)
        flush_period = declare(self, "flush_period", 0.5, "close a non-empty chunk at least this often (s)",
                               lo=0.01, hi=60.0)
        self.qos_depth = declare(self, "qos_depth", 100, "subscription queue depth", lo=1, hi=100000)
        self.status_period = declare(self, "status_period", 5.0, "progress line period (s, 0: none)", lo=0.0,
                                     hi=3600.0)
        if not topics and not self.record_all:
            raise NodeExit("nothing to record: set `topics` (list of names) or all:=true")
        self.wanted = {self.resolve_topic_name(t) for t in topics}
        self.exclude = set(exclude)
        path = Path(output) if output else Path.cwd() / time.strftime("bag_%Y%m%d_%H%M%S")
        try:
            self.typestore = make_typestore()
            self.bag = BagWriter(path, self.typestore, chunk_bytes=chunk_bytes, flush_period=flush_period).open()
        except (BagError, ValueError) as exc:
            raise NodeExit(str(exc)) from None
        self.failed_topics: dict[str, str] = {}
        self.subs = {}
        self.get_logger().info(f"recording into {path} "
                               f"({'all topics' if self.record_all else ', '.join(sorted(self.wanted))})")
        self._last_status = time.monotonic()
        # wall-clock timers: with use_sim_time the ROS clock stands still until /clock runs, and a simulator that
        # holds at t = 0 until the recorder subscribes would then wait for a recorder that never looks
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.discovery_period, self._discover, clock=steady)
        self.create_timer(min(flush_period, 0.5), self._tick, clock=steady)
        self._discover()

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.failed_topics:
                continue
            if self.record_all:
                if topic in self.exclude:
                    continue
            elif topic not in self.wanted:
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            self.get_logger().debug(f"discovered {topic} {types} with {len(pubs)} publisher(s)")
            if not pubs:
                continue  # only subscribers so far: no offered QoS to match yet
            if len(types) > 1:
                self.get_logger().warning(f"{topic} has several types {types}: recording {types[0]}")
            self._subscribe(topic, types[0], [qos_from_rclpy(p.qos_profile) for p in pubs])

    def _subscribe(self, topic: str, msgtype: str, offered) -> None:
        try:
            cls = import_msg_type(msgtype)
            self.bag.add_topic(topic, msgtype, offered)
        except (ImportError, UnknownTypeError) as exc:
            self.failed_topics[topic] = str(exc)
            if self.record_all:
                self.get_logger().warning(f"not recording {topic}: {exc}")
                return
            self.get_logger().error(f"cannot record requested topic {topic}: {exc}")
            self.exit_code = 3
            self.done = True
            return
        qos = qos_to_rclpy(adapt_qos(offered), depth=self.qos_depth)
        self.subs[topic] = self.create_subscription(cls, topic, lambda data, t=topic: self._on_msg(t, data), qos,
                                                    raw=True)
        self.get_logger().info(f"recording {topic} [{msgtype}] ({qos.reliability.name.lower()}, "
                               f"{qos.durability.name.lower()})")

    def _on_msg(self, topic: str, data: bytes) -> None:
        if not self.bag.is_open:
            return
        self.bag.write(topic, self.get_clock().now().nanoseconds, data)

    def _tick(self) -> None:
        if self.bag.is_open:
            self.bag.tick()
        if self.status_period and time.monotonic() - self._last_status >= self.status_period:
            self._last_status = time.monotonic()
            self.get_logger().info(f"{self.bag.message_count} messages on {len(self.subs)} topic(s), "
                                   f"{self.bag.chunks_written} chunks written")

    def close(self) -> None:
        if getattr(self, "bag", None) is None or not self.bag.is_open:
            return
        for sub in self.subs.values():
            self.destroy_subscription(sub)
        self.subs.clear()
        self.bag.close()
        counts = ", ".join(f"{t}: {s.count}" for t, s in sorted(self.bag.stats.items())) or "no topic"
        print(f"[record] bag closed: {self.bag.path} ({self.bag.message_count} messages; {counts})", flush=True)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_until_done(Recorder, args))


if __name__ == "__main__":
    main()
