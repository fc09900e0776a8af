"""``heartbeat``: a smoke-test talker for a graph.

Publishes, at ``rate_hz``, a counter on ``heartbeat`` (std_msgs/UInt64, reliable, depth 10) and a sensor_msgs/
JointState on ``joint_states`` (the four exo joints, sensor QoS; position = 0.1 sin, velocity = its derivative,
effort = the counter, header stamped). With ``count`` > 0 it stops after that many ticks and exits with
``exit_code`` (default 0): a known finite talker to check recorders, players and launch supervision.

    ros2 run exo_tools heartbeat --ros-args -p rate_hz:=50.0 -p count:=100 -r heartbeat:=beat
"""

from __future__ import annotations

import math
import sys

from exo_common.joints import JOINT_NAMES
from exo_common.node_util import SENSOR_QOS, declare
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64

from exo_tools.nodes._util import run_until_done


class Heartbeat(Node):
    def __init__(self) -> None:
        super().__init__("heartbeat")
        self.rate_hz = declare(self, "rate_hz", 50.0, "publish rate (Hz)", lo=0.1, hi=1000.0)
        self.count = declare(self, "count", 0, "ticks to publish before exiting (0: forever)", lo=0, hi=10**9)
        self.exit_code = 0
        self._final_code = declare(self, "exit_code", 0, "process exit code once `count` ticks are published",
                                   lo=0, hi=255)
        self.done = False
        self.n = 0
        self.pub_beat = self.create_publisher(UInt64, "heartbeat", QoSProfile(depth=10))
        self.pub_js = self.create_publisher(JointState, "joint_states", SENSOR_QOS)
        self.timer = self.create_timer(1.0 / self.rate_hz, self._tick)
        self.get_logger().info(f"publishing {self.pub_beat.topic_name} and {self.pub_js.topic_name} at "
                               f"{self.rate_hz:g} Hz" + (f", {self.count} ticks" if self.count else ""))

    def _tick(self) -> None:
        if self.done:
            return
        self.n += 1
        self.pub_beat.publish(UInt64(data=self.n))
        js = JointState()
        js.header.stamp = self.get_clock().now().to_msg()
        js.name = list(JOINT_NAMES)
        ph = 2 * math.pi * 0.5 * self.n / self.rate_hz
        js.position = [0.1 * math.sin(ph + k) for k in range(len(JOINT_NAMES))]
        js.velocity = [0.1 * math.pi * math.cos(ph + k) for k in range(len(JOINT_NAMES))]
        js.effort = [float(self.n)] * len(JOINT_NAMES)
        self.pub_js.publish(js)
        if self.count and self.n >= self.count:
            # reliable delivery of the last messages before the writer goes away with the process
            acked = self.pub_beat.wait_for_all_acked(Duration(seconds=1.0))
            self.get_logger().info(f"published {self.n} ticks{'' if acked else ' (not all acknowledged)'}, "
                                   f"exiting with code {self._final_code}")
            self.exit_code = self._final_code
            self.done = True


def main(args: list[str] | None = None) -> None:
    sys.exit(run_until_done(Heartbeat, args))


if __name__ == "__main__":
    main()
