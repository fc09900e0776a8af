"""Helpers for thin rclpy nodes: parameters with descriptors, sensor QoS, clean start-up and shutdown.

Follows the ros2/examples pattern: declare parameters at construction, fail early with a clear message on a bad
value, destroy the node and shut rclpy down in ``finally``.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
from typing import Any, Callable

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

#: sensor data on the hot path: best effort, depth 1 (DESIGN.md).
SENSOR_QOS: QoSProfile = QoSProfile(depth=1, reliability=qos_profile_sensor_data.reliability,
                                    history=qos_profile_sensor_data.history,
                                    durability=qos_profile_sensor_data.durability)
#: sensor data in simulated-time lockstep (``input_sync: exact``): best effort, but queued, so that a node that waits
#: for the inputs of one sample (exo_common.sensor_io.LockstepGate) loses none of the next samples meanwhile.
LOCKSTEP_QOS: QoSProfile = QoSProfile(depth=16, reliability=qos_profile_sensor_data.reliability,
                                      history=qos_profile_sensor_data.history,
                                      durability=qos_profile_sensor_data.durability)
#: commands: reliable, depth 1 (a stale command is worse than a lost one; the watchdog handles loss).
COMMAND_QOS: QoSProfile = QoSProfile(depth=1)


class ParameterError(ValueError):
    """A parameter has a value the node cannot run with."""


def declare(node: Node, name: str, default: Any, description: str, *, lo: float | None = None,
            hi: float | None = None, read_only: bool = False, choices: tuple[str, ...] | None = None) -> Any:
    """Declare a parameter with a descriptor (and range) and return its validated value."""
    desc = ParameterDescriptor(description=description, read_only=read_only)
    if choices:
        desc.additional_constraints = "one of: " + ", ".join(choices)
    if lo is not None and hi is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        elif isinstance(default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    try:
        value = node.declare_parameter(name, default, desc).value
    except Exception as exc:  # rclpy raises InvalidParameterValueException etc. with a terse text
        raise ParameterError(f"parameter '{name}': {exc}") from exc
    if choices and value not in choices:
        raise ParameterError(f"parameter '{name}' = {value!r}: must be one of {', '.join(choices)}")
    if lo is not None and isinstance(value, (int, float)) and not isinstance(value, bool) and value < lo:
        raise ParameterError(f"parameter '{name}' = {value}: below the minimum {lo}")
    if hi is not None and isinstance(value, (int, float)) and not isinstance(value, bool) and value > hi:
        raise ParameterError(f"parameter '{name}' = {value}: above the maximum {hi}")
    return value


#: executors a node can spin on (parameter ``executor`` of every node started by :func:`run_node`)
EXECUTORS: tuple[str, ...] = ("events", "single_threaded")
#: [s] longest wait of one spin round: bounds the reaction to a signal or a shutdown when idle
SPIN_TIMEOUT = 0.1


def make_executor(kind: str, context=None):
    """``events``: rclpy.experimental.EventsExecutor (callbacks dispatched from C++ as events arrive, no wait set
    rebuilt in Python per callback); ``single_threaded``: rclpy's SingleThreadedExecutor.

    Measured here (rclpy 7.1.6, 10 raw JointState subscriptions at 333 Hz each, on loopback): 23 us of
    CPU per message with ``events`` against 180 us with ``single_threaded`` spun by ``spin_once``, which also lost a
    quarter of the messages (docs/rates.md)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == "single_threaded":
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    raise ParameterError(f"parameter 'executor' = {kind!r}: must be one of {', '.join(EXECUTORS)}")


#: description of the ``realtime_priority`` parameter of every node started by :func:`run_node` (and of hot_path)
REALTIME_PRIORITY_DESCRIPTION = (
    "SCHED_FIFO priority (1-99) for every thread of this process, as ros2_control's controller_manager does; 0 = "
    "the normal scheduler. Needs CAP_SYS_NICE or an rtprio limit (/etc/security/limits.conf); without it the node "
    "warns and runs on. Only for nodes that block between ticks (a FIFO thread that never sleeps starves the core)")


def declare_realtime_priority(node: Node) -> int:
    """The node's ``realtime_priority`` parameter (declared here unless the node declared it itself)."""
    if node.has_parameter("realtime_priority"):
        return int(node.get_parameter("realtime_priority").value)
    return declare(node, "realtime_priority", 0, REALTIME_PRIORITY_DESCRIPTION, lo=0, hi=99, read_only=True)


def apply_realtime_priority(priority: int) -> str:
    """Put every thread of this process (DDS, executor and the main thread; threads started later inherit it) under
    SCHED_FIFO at ``priority``. Returns '' on success (or for priority 0), else why not."""
    if priority <= 0:
        return ""
    if not hasattr(os, "sched_setscheduler") or not os.path.isdir("/proc/self/task"):
        return "SCHED_FIFO is not available on this system"
    param = os.sched_param(int(priority))
    try:
        for tid in sorted(os.listdir("/proc/self/task")):
            try:
                os.sched_setscheduler(int(tid), os.SCHED_FIFO, param)
            except ProcessLookupError:
                continue        # a thread that ended meanwhile
    except PermissionError:
        return ("not permitted: needs CAP_SYS_NICE or an rtprio limit (e.g. '@realtime - rtprio 98' in "
                "/etc/security/limits.conf)")
    except OSError as exc:
        return str(exc)
    return ""


def use_realtime_priority(node: Node, priority: int) -> None:
    """Apply ``priority`` and say so in the node's log (a warning, not an error, when it is not permitted)."""
    if priority <= 0:
        return
    why = apply_realtime_priority(priority)
    if why:
        node.get_logger().warning(f"realtime_priority {priority}: {why}; running on the normal scheduler")
    else:
        node.get_logger().info(f"realtime_priority {priority}: every thread of the process runs under SCHED_FIFO")


class StopRequest:
    """SIGINT/SIGTERM only set a flag that the spin loop reads between rounds. rclpy's own handlers would raise
    KeyboardInterrupt inside whichever callback is running (the EventsExecutor then logs it as a callback failure)
    or shut the context down under a callback that is publishing. Use with
    ``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)``."""

    def __init__(self) -> None:
        self.signal: str | None = None
        self._previous = {sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _on_signal(self, signum, _frame) -> None:
        self.signal = signal.Signals(signum).name

    def __call__(self) -> bool:
        return self.signal is not None

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def spin_until(executor, context, should_stop: Callable[[], bool] = lambda: False,
               timeout_sec: float = SPIN_TIMEOUT) -> None:
    """Spin until ``should_stop()`` (checked every ``timeout_sec``) or the context shuts down.

    Rounds of ``spin_until_future_complete(never, timeout)`` rather than ``spin()``: with rclpy 7.1.6 the
    EventsExecutor's ``spin()`` without a timeout keeps 40-60 % of a core busy while idle and returns neither on
    SIGINT/SIGTERM nor on context shutdown; with a timeout it idles at < 1 %, returns on both, and one round
    dispatches all callbacks of ``timeout_sec`` inside C++. The same loop serves the SingleThreadedExecutor.

    Before the first round, everything built at start-up (nodes, models, solvers) is moved out of the garbage
    collector's reach (``gc.freeze``), so that a collection during a tick scans only what the ticks allocate."""
    gc.collect()
    gc.freeze()
    never = Future()
    while context.ok() and not should_stop():
        executor.spin_until_future_complete(never, timeout_sec=timeout_sec)


def run_node(factory: Callable[[], Node], args: list[str] | None = None, executor: str = "single_threaded") -> int:
    """Create the node, spin it until Ctrl-C/SIGTERM or until it shuts its context down, always clean up.

    Every node started this way has the read-only parameters ``executor`` (``events`` | ``single_threaded``; the
    default is the node's choice, ``executor``) and ``realtime_priority`` (0 = normal scheduling). Returns a process
    exit code: 0, or 2 for a bad parameter."""
    stop = StopRequest()
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    ex = None
    code = 0
    try:
        node = factory()
        kind = declare(node, "executor", executor, "executor this node spins on: events "
                       "(rclpy.experimental.EventsExecutor) or single_threaded", choices=EXECUTORS, read_only=True)
        priority = declare_realtime_priority(node)
        ex = make_executor(kind, node.context)
        ex.add_node(node)
        use_realtime_priority(node, priority)     # after the executor: its threads exist by now
        spin_until(ex, node.context, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterError as exc:
        print(f"[error] {exc}", file=sys.stderr)
        code = 2
    finally:
        if ex is not None:
            try:
                ex.shutdown()
            except Exception as exc:  # closing must never hide the original error
                print(f"[warn] executor shutdown failed: {exc}", file=sys.stderr)
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                try:
                    close()
                except Exception as exc:  # closing must never hide the original error
                    print(f"[warn] close failed: {exc}", file=sys.stderr)
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except Exception:  # try_shutdown can race the signal handler (ENV.md)
            pass
        stop.restore()
    return code


def declare_input_sync(node: Node, waits_for: str, release: Callable[[], None]):
    """The ``input_sync`` and ``sync_max_wait`` parameters of a node that ticks on joint_states; returns (the
    exo_common.sensor_io.LockstepGate or None, the QoS for its input subscriptions). With ``exact`` a steady-clock
    timer calls ``release`` every 20 ms, so a tick whose wait expired is released also while the simulated clock
    stands still. ``waits_for`` says in the parameter's description what an exact tick waits for."""
    from exo_common.sensor_io import LockstepGate

    sync = declare(node, "input_sync", "latest", "latest: tick on the latest inputs (wall-clock graphs, hardware); "
                   f"exact: wait for {waits_for} (simulated-time lockstep: the graph then computes what the batch "
                   "mode computes)", choices=("latest", "exact"), read_only=True)
    max_wait = declare(node, "sync_max_wait", 0.5, "[s] wall time an exact-sync tick waits for its inputs before it "
                       "runs on the latest ones (counted as late on diagnostics)", lo=1e-3, hi=10.0, read_only=True)
    if sync != "exact":
        return None, SENSOR_QOS
    from rclpy.clock import Clock, ClockType

    node.create_timer(0.02, release, clock=Clock(clock_type=ClockType.STEADY_TIME))
    return LockstepGate(max_wait), LOCKSTEP_QOS
