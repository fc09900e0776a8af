"""hot_path: the WECC hot path composed into ONE process: gait-state machine, estimator, haptic renderer and one
controller, still separate nodes with their usual names, spun by one executor (DESIGN.md, "Rates and budgets").

    ros2 run exo_control hot_path --ros-args \\
        --params-file $(exo_config)/params/hot_path.yaml --params-file $(exo_config)/params/gait_state.yaml \\
        --params-file $(exo_config)/params/estimator.yaml --params-file $(exo_config)/params/haptic_renderer.yaml \\
        --params-file $(exo_config)/params/wecc.yaml

What it is: a fixed component container. The process holds a small ``hot_path`` node (like the ComponentManager
node of a ROS 2 component container) whose parameters choose the controller (``controller``: wecc | simplified |
no_drive) and the executor (``executor``: events = rclpy.experimental.EventsExecutor, the default, or
single_threaded), plus the four composed nodes, named ``gait_state_node``, ``estimator_node``,
``haptic_renderer_node`` and ``wecc_node`` / ``simplified_node`` / ``no_drive_node``: the params files of the
separate executables apply unchanged (each file's section matches its node), and so do the topics.

Command-line arguments apply to the whole process, as in any ROS 2 container: ``-r joint_torque_cmd:=x`` remaps
the topic in every node, ``-r wecc_node:joint_torque_cmd:=x`` in one node only, ``-p estimator_node:mode:=...`` sets
one node's parameter (put it AFTER the ``--params-file`` arguments: the last value on the command line wins; a
launch file's inline ``param`` values reach all five nodes, so use them only for names that mean the same in all,
like ``dt`` or ``use_sim_time``, and params files otherwise). Do not use a bare ``-r __node:=name`` (it would give
all five nodes the same name); use ``-r wecc_node:__node:=name`` for one node.

Why one process: there is no scheduler hand-off between processes on the 2-core machine, and the topics the four
nodes exchange (gait_state, interaction_torque, interaction_torque_desired) need no round trip through DDS: with
``intra_process`` (default true) exo_control.nodes.intra_process hands them to the composed subscribers as Python
objects (they are still published, for the recorder and other processes), and each sensor
topic comes through ONE subscription handed to every node that wants it (4 DDS callbacks per sample instead of 14).
Rates and figures: docs/rates.md. The controller node is constructed and added to the executor first: it subscribes
first, so the hub calls its joint_states tick before the estimator's and renderer's (without the hub the
SingleThreadedExecutor dispatches ready callbacks in node order, the EventsExecutor in arrival order). Either way it
uses the estimate and tau* of the previous sample, as in the graph of separate processes (the estimate "normally one
tick old", exo_control.nodes.torque_cmd_node) and as the batch ControlPipeline reproduces it.

Start-up and shutdown follow exo_common.node_util.run_node for several nodes: any node failing to construct (bad
parameter: exit code 2) destroys those already made; Ctrl-C/SIGINT or SIGTERM ends the spin loop between two
callbacks (StopRequest), each node's ``close()`` (if any) is called, the nodes are destroyed in reverse order and
rclpy is shut down; exit code 0.
"""

from __future__ import annotations

import sys
from typing import Any, Callable

import rclpy
from exo_common.node_util import (
    EXECUTORS,
    SPIN_TIMEOUT,
    ParameterError,
    StopRequest,
    declare,
    declare_realtime_priority,
    make_executor,
    spin_until,
    use_realtime_priority,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from exo_control.nodes.intra_process import IntraProcessHub, composed

NODE_NAME = "hot_path"
CONTROLLERS: tuple[str, ...] = ("wecc", "simplified", "no_drive")


def controller_class(name: str) -> type[Node]:
    """The controller node class for ``controller`` = wecc | simplified | no_drive."""
    if name == "wecc":
        from exo_control.nodes.wecc_node import WeccNode
        return WeccNode
    if name == "simplified":
        from exo_control.nodes.simplified_node import SimplifiedNode
        return SimplifiedNode
    if name == "no_drive":
        from exo_control.nodes.no_drive_node import NoDriveNode
        return NoDriveNode
    raise ParameterError(f"parameter 'controller' = {name!r}: must be one of {', '.join(CONTROLLERS)}")


def composed_node_classes(controller: str) -> list[type[Node]]:
    """The composed nodes in executor order: the controller first (see the module docstring), then the haptic
    renderer, the estimator and the gait-state machine."""
    from exo_estimation.nodes.estimator_node import EstimatorNode
    from exo_estimation.nodes.gait_state_node import GaitStateNode

    from exo_control.nodes.haptic_renderer_node import HapticRendererNode

    return [controller_class(controller), HapticRendererNode, EstimatorNode, GaitStateNode]


class HotPathNode(Node):
    """The container's own node: holds the composition parameters and reports what it composed."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.controller = declare(self, "controller", "wecc", "controller composed into the hot path (the same "
                                  "node and params file as its separate executable)", choices=CONTROLLERS,
                                  read_only=True)
        self.executor_kind = declare(self, "executor", "events", "events (rclpy.experimental.EventsExecutor) or "
                                     "single_threaded (rclpy SingleThreadedExecutor)", choices=EXECUTORS,
                                     read_only=True)
        self.intra_process = declare(self, "intra_process", True, "deliver the topics the composed nodes exchange "
                                     "inside the process, and each outside topic through one subscription "
                                     "(exo_control.nodes.intra_process); false: every node subscribes on DDS",
                                     read_only=True)
        self.realtime_priority = declare_realtime_priority(self)


class HotPath:
    """The composed process: the container node, the four nodes and their executor (usable in-process too)."""

    def __init__(self, context=None) -> None:
        self.context = context
        self.nodes: list[Node] = []
        self.executor = None
        self.hub: IntraProcessHub | None = None
        try:
            self.host = HotPathNode(context=context)
            self.nodes.append(self.host)
            self.hub = IntraProcessHub() if self.host.intra_process else None
            for cls in composed_node_classes(self.host.controller):
                self.nodes.append((composed(cls, self.hub) if self.hub else cls)(context=context))
            external = self.hub.connect(self.host) if self.hub else []
            self.executor = make_executor(self.host.executor_kind, context)
            for node in self.nodes[1:] + [self.host]:
                self.executor.add_node(node)
            use_realtime_priority(self.host, self.host.realtime_priority)
        except BaseException:
            self.close()
            raise
        names = ", ".join(n.get_name() for n in self.nodes[1:])
        route = (f"; intra-process delivery, one subscription each for {', '.join(external)}" if self.hub
                 else "; every node subscribes on DDS")
        self.host.get_logger().info(f"hot path ready: {names} on one {self.host.executor_kind} executor{route}")

    def spin(self, should_stop: Callable[[], bool] = lambda: False, timeout_sec: float = SPIN_TIMEOUT) -> None:
        """Spin until ``should_stop()`` (checked every ``timeout_sec``) or the context shuts down.

        Rounds of ``spin_until_future_complete(never, timeout)`` rather than ``spin()``: measured here with rclpy
        7.1.6, the EventsExecutor's ``spin()`` without a timeout keeps 40-60 % of a core busy while idle and returns
        neither on SIGINT/SIGTERM nor on context shutdown; with a timeout it idles at < 1 %, returns on both, and
        one round dispatches all callbacks of ``timeout_sec`` inside C++ (``spin_once`` would return to Python after
        each callback). The same loop serves the SingleThreadedExecutor."""
        spin_until(self.executor, self.host.context, should_stop, timeout_sec)

    def close(self) -> None:
        """Stop the executor, close and destroy every node (reverse order). Safe to call twice."""
        if self.executor is not None:
            try:
                self.executor.shutdown()
            except Exception as exc:  # never hide the reason we are closing
                print(f"[warn] executor shutdown failed: {exc}", file=sys.stderr)
            self.executor = None
        while self.nodes:
            node = self.nodes.pop()
            close = getattr(node, "close", None)
            if callable(close):
                try:
                    close()
                except Exception as exc:
                    print(f"[warn] {node.get_name()}: close failed: {exc}", file=sys.stderr)
            node.destroy_node()


def main(args: list[str] | None = None) -> int:
    stop = StopRequest()
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    hot = None
    code = 0
    try:
        hot = HotPath()
        hot.spin(stop)
        if stop.signal:
            hot.host.get_logger().info(f"{stop.signal}: stopping the hot path")
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterError as exc:
        print(f"[error] {exc}", file=sys.stderr)
        code = 2
    finally:
        if hot is not None:
            hot.close()
        try:
            rclpy.try_shutdown()
        except Exception:  # nothing left to do about a failed shutdown at exit
            pass
        stop.restore()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
