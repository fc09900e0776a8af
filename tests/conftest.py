"""Fixtures for system tests: every test graph gets its own ROS_DOMAIN_ID and its processes always stop."""

import os
import threading
import time
from pathlib import Path

import pytest
from exo_tools.core.procs import ProcessGroup, ros_env, unique_domain_id


@pytest.fixture
def domain_id() -> int:
    return unique_domain_id()


@pytest.fixture
def graph_env(domain_id):
    return ros_env(domain_id)


@pytest.fixture
def graph():
    """A ProcessGroup stopped (SIGINT -> SIGTERM -> SIGKILL) at teardown, even when the test fails."""
    group = ProcessGroup()
    try:
        yield group
    finally:
        group.stop_all()


# ----------------------------------------------------------------------------------------------------------------
# exo_tools system-test helpers: installed executables, an in-process rclpy context, bags made by rosbags

ROOT = Path(__file__).resolve().parent.parent


def _tool(name: str) -> Path:
    path = ROOT / "ros_ws" / "install" / "exo_tools" / "lib" / "exo_tools" / name
    if not path.exists():
        pytest.skip(f"{path} is not installed: run ros_ws/setup.sh")
    return path


@pytest.fixture(scope="session")
def tool():
    """``tool('record')`` -> path of the installed exo_tools executable (skips when the workspace is not built)."""
    return _tool


class RosSide:
    """An rclpy context of the test process on the graph's ROS_DOMAIN_ID, spun in a background thread."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []
        self.received: dict[str, list[bytes]] = {}
        self.lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._stop = threading.Event()
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down under us at teardown
                break

    def node(self, name: str):
        from rclpy.node import Node

        n = Node(name, context=self.context)
        self.nodes.append(n)
        self.executor.add_node(n)
        return n

    def listen(self, topic: str, msg_type, qos) -> list[bytes]:
        """Raw subscription; returns the (growing) list of received CDR byte strings."""
        n = self.node(f"listener_{len(self.nodes)}")
        buf: list[bytes] = []
        self.received[topic] = buf

        def cb(data, buf=buf):
            with self.lock:
                buf.append(bytes(data))

        n.create_subscription(msg_type, topic, cb, qos, raw=True)
        return buf

    def wait_for(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return True
            time.sleep(0.02)
        with self.lock:
            return predicate()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)
        self.context.try_shutdown()


@pytest.fixture
def ros_side(domain_id):
    """In-process rclpy (own Context, no signal handlers) on the test's ROS_DOMAIN_ID; always shut down."""
    side = RosSide(domain_id)
    try:
        yield side
    finally:
        side.close()
