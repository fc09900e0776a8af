"""Shared pieces of the exo_tools nodes: QoS conversion between rclpy and rosbag2's stored form, message-type
import by name, and a spin loop that ends when the node says it is done (with an exit code)."""

from __future__ import annotations

import importlib
import sys
from typing import Callable

import rclpy
from exo_common.node_util import EXECUTORS, StopRequest, declare, make_executor, spin_until
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from exo_tools.core.bag import INFINITE

_INF_NS = INFINITE.sec * 10**9  # anything this long or longer is "infinite"


class NodeExit(Exception):
    """Raised by a node's constructor to end the process with a clear message and a non-zero code."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code


def import_msg_type(msgtype: str):
    """``'sensor_msgs/msg/JointState'`` -> the rclpy message class. Raises ImportError with a clear message."""
    parts = msgtype.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ImportError(f"type '{msgtype}' is not of the form pkg/msg/Name")
    try:
        module = importlib.import_module(f"{parts[0]}.msg")
        return getattr(module, parts[2])
    except (ImportError, AttributeError) as exc:
        raise ImportError(f"message type '{msgtype}' cannot be imported ({type(exc).__name__}: {exc}); "
                          f"is its package built and sourced?") from None


def _time(d: Duration) -> QosTime:
    ns = d.nanoseconds
    if ns >= _INF_NS:
        return INFINITE
    return QosTime(*divmod(int(ns), 10**9))


def qos_from_rclpy(p: QoSProfile) -> Qos:
    """rclpy profile (e.g. a publisher's offered QoS) -> rosbags' Qos for offered_qos_profiles."""
    def enum(cls, value, unknown):
        try:
            return cls(int(value))
        except ValueError:
            return unknown

    return Qos(enum(QosHistory, p.history, QosHistory.UNKNOWN), int(p.depth),
               enum(QosReliability, p.reliability, QosReliability.UNKNOWN),
               enum(QosDurability, p.durability, QosDurability.UNKNOWN),
               _time(p.deadline), _time(p.lifespan),
               enum(QosLiveliness, p.liveliness, QosLiveliness.UNKNOWN),
               _time(p.liveliness_lease_duration), bool(p.avoid_ros_namespace_conventions))


def qos_to_rclpy(q: Qos, depth: int | None = None) -> QoSProfile:
    """rosbags' Qos -> an rclpy profile; unknown policies become the defaults, infinite durations stay unset."""
    history = HistoryPolicy.KEEP_ALL if q.history == QosHistory.KEEP_ALL else HistoryPolicy.KEEP_LAST
    reliability = {QosReliability.RELIABLE: ReliabilityPolicy.RELIABLE,
                   QosReliability.BEST_EFFORT: ReliabilityPolicy.BEST_EFFORT}.get(q.reliability,
                                                                                  ReliabilityPolicy.RELIABLE)
    durability = {QosDurability.TRANSIENT_LOCAL: DurabilityPolicy.TRANSIENT_LOCAL}.get(q.durability,
                                                                                       DurabilityPolicy.VOLATILE)
    kwargs = {}
    for name in ("deadline", "lifespan", "liveliness_lease_duration"):
        t: QosTime = getattr(q, name)
        if t != INFINITE and (t.sec or t.nsec) and t.sec < INFINITE.sec:
            kwargs[name] = Duration(seconds=t.sec, nanoseconds=t.nsec)
    if q.liveliness == QosLiveliness.MANUAL_BY_TOPIC:
        kwargs["liveliness"] = LivelinessPolicy.MANUAL_BY_TOPIC
    return QoSProfile(history=history, depth=max(1, depth if depth is not None else q.depth),
                      reliability=reliability, durability=durability,
                      avoid_ros_namespace_conventions=q.avoid_ros_namespace_conventions, **kwargs)


def init_or_explain(args: list[str] | None, **kwargs) -> bool:
    """``rclpy.init``; bad ROS arguments (e.g. an unparsable ``-p``) give one clear line instead of a traceback."""
    from rclpy._rclpy_pybind11 import RCLError

    try:
        rclpy.init(args=args if args is not None else sys.argv, **kwargs)
    except RCLError as exc:
        print(f"[error] invalid ROS arguments: {str(exc).split(', at /')[0]}", file=sys.stderr, flush=True)
        return False
    return True


def run_until_done(factory: Callable[[], Node], args: list[str] | None = None, executor: str = "events") -> int:
    """Create the node and spin until it sets ``node.done`` (or Ctrl-C/SIGTERM); returns ``node.exit_code``.

    A :class:`NodeExit` from the constructor prints ``[error] ...`` and returns its code, without a traceback.
    The node's ``close()`` (if any) always runs, also on Ctrl-C/SIGTERM. The node gets a read-only parameter
    ``executor`` (exo_common.node_util.make_executor; default ``events``: a recorder of ten 333 Hz topics costs
    about a fifth of the CPU it costs on a SingleThreadedExecutor).
    """
    stop = StopRequest()
    if not init_or_explain(args, signal_handler_options=SignalHandlerOptions.NO):
        stop.restore()
        return 2
    node = None
    ex = None
    code = 0
    try:
        node = factory()
        kind = declare(node, "executor", executor, "executor this node spins on: events "
                       "(rclpy.experimental.EventsExecutor) or single_threaded", choices=EXECUTORS, read_only=True)
        ex = make_executor(kind, node.context)
        ex.add_node(node)
        spin_until(ex, node.context, lambda: stop() or getattr(node, "done", False))
        code = int(getattr(node, "exit_code", 0))
    except (KeyboardInterrupt, ExternalShutdownException):
        code = int(getattr(node, "exit_code", 0)) if node is not None else 0
    except NodeExit as exc:
        print(f"[error] {exc}", file=sys.stderr, flush=True)
        code = exc.code
    except Exception as exc:  # a parameter error and the like: a clear line, not a traceback
        from exo_common.node_util import ParameterError

        if not isinstance(exc, ParameterError):
            raise
        print(f"[error] {exc}", file=sys.stderr, flush=True)
        code = 2
    finally:
        if ex is not None:
            try:
                ex.shutdown()
            except Exception as exc:  # closing must never hide the original error
                print(f"[warn] executor shutdown failed: {exc}", file=sys.stderr, flush=True)
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                try:
                    close()
                except Exception as exc:
                    print(f"[error] close failed: {exc}", file=sys.stderr, flush=True)
                    code = code or 1
            code = int(getattr(node, "exit_code", code)) or code
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except Exception:  # try_shutdown can race the signal handler (ENV.md)
            pass
        stop.restore()
    return code
