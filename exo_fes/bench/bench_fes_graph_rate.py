"""Benchmark: the rate the FES graph holds in wall time (issue 6 point 4), and the cost of one core tick.

Starts fes_controller_node + stim_allocator_node (installed executables, own ROS_DOMAIN_ID, localhost only),
publishes joint_states (the reference gait) at each rate for a few seconds, and counts the stim_cmd answers that
carry the sample's stamp: answered fraction and sample → stim_cmd latency (median, p99). Prints figures only.

    . ros_ws/env.sh && python exo_fes/bench/bench_fes_graph_rate.py [--rates 250 500 1000] [--seconds 5] \
        [--executors events single_threaded]
"""

from __future__ import annotations

import argparse
import threading
import time

import numpy as np


def core_tick_us(n: int = 5000) -> tuple[float, float]:
    """Median cost of one controller + allocator tick (no ROS) [us]."""
    from exo_fes.core.allocator import AllocatorConfig, StimAllocator
    from exo_fes.core.controller import FesControllerConfig, FesInput, HybridFesController
    from exo_fes.core.safety import SafetyLimits
    from exo_fes.core.trajectory import GaitReference

    ref = GaitReference.for_speed(0.8)
    ctrl = HybridFesController(FesControllerConfig(), ref)
    ctrl.enable(True, True)
    alloc = StimAllocator(AllocatorConfig(), SafetyLimits())
    times = []
    for k in range(n):
        s = ref.sample(k * 1e-3)
        t0 = time.perf_counter()
        out = ctrl.update(FesInput(k * 1e-3, s.q - 0.01, s.qd, np.zeros(2)))
        alloc.update(k * 1e-3, out.u_kappa, out.u_s)
        times.append(time.perf_counter() - t0)
    a = np.array(times) * 1e6
    return float(np.median(a)), float(np.percentile(a, 99))


def graph_rate(rates: list[float], seconds: float, executor: str = "events") -> None:
    import rclpy
    from exo_common.joints import JOINT_NAMES
    from exo_common.node_util import COMMAND_QOS, SENSOR_QOS
    from exo_fes.core.trajectory import GaitReference
    from exo_tools.core.procs import ProcessGroup, installed_executable, ros_env, unique_domain_id
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from exo_msgs.msg import StimulationCommand

    dom = unique_domain_id()
    env = ros_env(dom)
    ref = GaitReference.for_speed(0.8)
    args = ["--ros-args", "-p", "kinematic_delay:=0.2", "-p", "safety.watchdog:=0.5",
            "-p", "safety.current_stop_factor:=1000.0", "-p", f"executor:={executor}"]
    with ProcessGroup(out=None) as group:
        for exe in ("fes_controller_node", "stim_allocator_node"):
            p = group.start(exe, [installed_executable("exo_fes", exe), *args], env=env)
            if not p.wait_for_line("ready", 30.0):
                raise SystemExit(f"{exe} did not start")
        ctx = Context()
        rclpy.init(context=ctx, domain_id=dom, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("fes_bench", context=ctx)
        pub = node.create_publisher(JointState, "joint_states", SENSOR_QOS)
        sent: dict[int, float] = {}
        lat: list[float] = []
        lock = threading.Lock()

        def on_stim(m: StimulationCommand) -> None:
            key = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            with lock:
                t = sent.pop(key, None)
            if t is not None:
                lat.append(time.perf_counter() - t)

        node.create_subscription(StimulationCommand, "stim_cmd", on_stim, COMMAND_QOS)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        th = threading.Thread(target=ex.spin, daemon=True)
        th.start()
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and node.count_subscribers("fes/joint_command") < 1:
            time.sleep(0.05)
        time.sleep(1.0)
        try:
            for rate in rates:
                with lock:
                    sent.clear()
                lat.clear()
                n = int(rate * seconds)
                period = 1.0 / rate
                t_next = time.perf_counter()
                for _ in range(n):
                    now = node.get_clock().now()
                    s = ref.sample(now.nanoseconds * 1e-9)
                    m = JointState()
                    m.header.stamp = now.to_msg()
                    m.name = list(JOINT_NAMES)
                    m.position = [float(x) for x in s.q - 0.01]
                    m.velocity = [float(x) for x in s.qd]
                    m.effort = [0.0] * 4
                    with lock:
                        sent[now.nanoseconds] = time.perf_counter()
                    pub.publish(m)
                    t_next += period
                    delay = t_next - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                time.sleep(0.3)
                a = np.array(lat) * 1e3
                med = float(np.median(a)) if a.size else float("nan")
                p99 = float(np.percentile(a, 99)) if a.size else float("nan")
                print(f"rate {rate:7.1f} Hz: answered {a.size / n * 100:5.1f} % of {n}, "
                      f"joint_states -> stim_cmd latency median {med:.2f} ms, p99 {p99:.2f} ms")
        finally:
            ex.shutdown()
            th.join(timeout=5.0)
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rates", type=float, nargs="+", default=[250.0, 500.0, 1000.0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--executors", nargs="+", default=["events"], choices=("events", "single_threaded"),
                    help="executor parameter of the two FES nodes; several: one graph each, in this order")
    a = ap.parse_args()
    med, p99 = core_tick_us()
    print(f"core tick (controller + allocator, no ROS): median {med:.1f} us, p99 {p99:.1f} us")
    for executor in a.executors:
        print(f"executor {executor}:")
        graph_rate(a.rates, a.seconds, executor)


if __name__ == "__main__":
    main()
