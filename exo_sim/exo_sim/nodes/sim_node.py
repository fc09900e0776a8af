"""sim_node: the simulated exoskeleton behind the same topics, types and units as the CAN bridge.

Publishes at the control rate ``joint_states`` (effort = strain-gauge torque), ``imu`` (frame backpack, rotation
about z by the pitch), ``foot_force/left|right`` (force.x forward, force.y up) with SENSOR_QOS, ``drive_status``
and ``safety_state``; ``diagnostics`` (safety + timing) at ``diagnostics_rate`` and at once on a rejected command;
``sim/ground_truth`` (reliable, depth 100) every tick; ``/clock`` in simulated-time mode. All messages of one tick
carry the sample's stamp. Subscribes ``joint_torque_cmd`` (subset of joints allowed), ``stim_cmd``, ``estop``;
serves ``safety/reset`` (std_srvs/Trigger). The plant and the last-hop safety live in exo_sim.core (ExoSim,
LastHop); this node converts messages, declares parameters and times the loop:

- ``sim_time_mode: false``: wall-clock real time, one tick per timer period;
- ``sim_time_mode: true``: simulated time as fast as possible, publishing /clock; with ``lockstep: true`` tick k+1
  is stepped only once a command stamped with sample k has arrived (or after ``lockstep_timeout`` s wall, then it
  counts a missed tick). Until the first command arrives the first sample is re-sent every ``lockstep_timeout``
  for up to ``start_wait`` s (DDS discovery), so a controller started with the simulator misses nothing.

In both modes a "missed tick" is a tick stepped before any command stamped with the previous sample had arrived
(counted from the first command on); the sample -> command latency is measured in wall time. In wall-clock mode a
"missed deadline" is a missed tick or an answer that arrived after the SCHEDULED time of the next tick (a late
simulator tick does not hide a late answer). All go to the diagnostics and to the summary line printed at exit
(``sim_node summary: key=value ...``). In wall-clock mode the plant is stepped as soon as the answer to the current
sample arrives, and the new sample is published at the tick itself, so the controllers get the whole period.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from exo_common.joints import JOINT_NAMES
from exo_common.node_util import (
    COMMAND_QOS,
    SENSOR_QOS,
    ParameterError,
    declare,
    declare_realtime_priority,
    run_node,
)
from exo_common.sensor_io import pitch_quaternion
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from exo_msgs.msg import DriveState, DriveStatus, JointTorqueCommand, SafetyState, SimGroundTruth, StimulationCommand
from exo_sim.core.config import SimConfig
from exo_sim.core.last_hop import POWER_LIMIT, VELOCITY_DAMPING, VELOCITY_LIMIT, LastHop, LastHopConfig, plant_limits
from exo_sim.core.plant import ExoSim

NODE_NAME = "sim_node"
TRUTH_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)   # evaluation must not lose it
_STATUSWORD_OPERATION_ENABLED = 0x0027
_STATUSWORD_QUICK_STOP = 0x0007


def to_time(t_ns: int) -> Time:
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def time_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class TimingStats:
    """Missed ticks and sample -> command latency (wall time), pure bookkeeping."""

    def __init__(self, keep: int = 20000) -> None:
        self.ticks = 0
        self.counted = 0            # ticks since the first command
        self.missed = 0
        self.late = 0               # commands for an older sample than the latest
        self.late_answers = 0       # wall-clock mode: answered, but after the scheduled time of the next tick
        self.latency = deque(maxlen=keep)
        self.armed = False

    def figures(self) -> dict[str, float]:
        lat = np.asarray(self.latency, float) * 1e3
        return {
            "ticks": self.ticks, "counted_ticks": self.counted, "missed_ticks": self.missed,
            "missed_share": self.missed / self.counted if self.counted else 0.0, "late_commands": self.late,
            "late_answers": self.late_answers, "deadline_missed": self.missed + self.late_answers,
            "deadline_missed_share": (self.missed + self.late_answers) / self.counted if self.counted else 0.0,
            "latency_median_ms": float(np.median(lat)) if lat.size else math.nan,
            "latency_p99_ms": float(np.percentile(lat, 99)) if lat.size else math.nan,
            "latency_max_ms": float(lat.max()) if lat.size else math.nan,
        }


class SimNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        d = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        # --- plant parameters: every SimConfig field, with its description and range ---------------------------
        values = {}
        for name, default, meta in SimConfig.field_specs():
            if isinstance(default, dict):
                continue  # nested mappings (muscle) come from muscle_file
            self._coerce_override(name, default)
            values[name] = d(name, default, meta["description"], lo=meta.get("lo"), hi=meta.get("hi"),
                             read_only=True, choices=meta.get("choices"))
        muscle_file = d("muscle_file", "", "FES muscle parameters YAML (config/params/muscle.yaml form); '' = the "
                        "model's defaults", read_only=True)
        # --- node parameters -----------------------------------------------------------------------------------
        for name, default in (("duration", 0.0), ("lockstep_timeout", 0.1), ("start_wait", 10.0),
                              ("command_timeout", 0.05), ("stim_timeout", 0.1), ("velocity_damping", 5.0),
                              ("diagnostics_rate", 2.0), ("progress_period", 5.0),
                              ("start_delay", 0.0), ("truth_subscribers", 0), ("joint_states_subscribers", 0),
                              ("foot_force_subscribers", 0)):
            self._coerce_override(name, default)
        self.sim_time_mode = d("sim_time_mode", False, "false: wall-clock real time; true: simulated time as fast "
                               "as possible, publishing /clock", read_only=True)
        self.lockstep = d("lockstep", False, "simulated-time mode: step tick k+1 only after a command stamped with "
                          "sample k arrived (or lockstep_timeout passed)", read_only=True)
        self.lockstep_timeout = d("lockstep_timeout", 0.1, "[s wall] lockstep: longest wait for the command, then "
                                  "step anyway and count a missed tick", lo=0.001, hi=10.0, read_only=True)
        self.start_wait = d("start_wait", 10.0, "[s wall] lockstep: re-send the first sample until a controller "
                            "answers, at most this long", lo=0.0, hi=600.0, read_only=True)
        self.start_delay = d("start_delay", 0.0, "[s wall] hold at t = 0 (publishing the first sample) this long "
                             "before stepping, so recorders and controllers discover the topics", lo=0.0, hi=600.0,
                             read_only=True)
        self.truth_subscribers = d("truth_subscribers", 0, "hold at t = 0 until sim/ground_truth has this many "
                                   "subscribers (e.g. 1 = the recorder), at most start_wait s; 0 = do not wait",
                                   lo=0, hi=100, read_only=True)
        self.js_subscribers = d("joint_states_subscribers", 0, "hold at t = 0 until joint_states has this many "
                                "subscribers (a lockstep graph: every node that ticks on it, and the recorder), at "
                                "most start_wait s; 0 = do not wait", lo=0, hi=100, read_only=True)
        self.feet_subscribers = d("foot_force_subscribers", 0, "hold at t = 0 until each foot_force topic has this "
                                  "many subscribers, at most start_wait s; 0 = do not wait", lo=0, hi=100,
                                  read_only=True)
        self.duration = d("duration", 0.0, "[s sim] stop and exit 0 after this much simulated time (0 = forever)",
                          lo=0.0, hi=1e6, read_only=True)
        timeout = d("command_timeout", 0.05, "[s] per-joint command watchdog: older -> zero torque on that joint",
                    lo=0.001, hi=5.0, read_only=True)
        stim_timeout = d("stim_timeout", 0.1, "[s] stale stim_cmd -> stimulation off", lo=0.001, hi=5.0,
                         read_only=True)
        p_max = list(d("power_limit", [POWER_LIMIT] * 4, "[W] last-hop power limit per joint (WECC (26))",
                       read_only=True))
        qd_max = list(d("velocity_limit", [VELOCITY_LIMIT] * 4, "[rad/s] last-hop velocity limit per joint (WECC "
                        "(27))", read_only=True))
        damping = d("velocity_damping", VELOCITY_DAMPING, "[Nm s/rad] damping beyond the velocity limit", lo=0.0,
                    hi=100.0, read_only=True)
        pw_max = d("max_pulse_width", 500.0, "[us] stimulator pulse-width limit", lo=1.0, hi=1000.0, read_only=True)
        i_max = d("max_current", 130.0, "[mA] stimulator current limit", lo=1.0, hi=200.0, read_only=True)
        f_max = d("max_frequency", 100.0, "[Hz] stimulator frequency limit", lo=1.0, hi=200.0, read_only=True)
        self._coerce_override("status_rate", 50.0)
        status_rate = d("status_rate", 50.0, "[Hz sim] drive_status and safety_state (as the CAN bridge: 50; at most "
                        "the control rate; a safety change is published at once)", lo=0.1, hi=2000.0, read_only=True)
        self._coerce_override("max_catch_up", 3)
        self.max_catch_up = d("max_catch_up", 3, "wall-clock mode: ticks stepped at most per timer call to catch up "
                              "with the wall clock after a late timer (1 = never catch up)", lo=1, hi=50,
                              read_only=True)
        diag_rate = d("diagnostics_rate", 2.0, "[Hz wall] diagnostics (also at once on a rejected command)",
                      lo=0.1, hi=50.0, read_only=True)
        self.progress_period = d("progress_period", 5.0, "[s sim] progress log period (0 = none)", lo=0.0, hi=1e4,
                                 read_only=True)
        self.frame_id = d("frame_id", "", "header frame_id of joint_states", read_only=True)
        self.imu_frame = d("imu_frame_id", "backpack", "header frame_id of imu", read_only=True)
        for name, v in (("power_limit", p_max), ("velocity_limit", qd_max)):
            if len(v) != 4 or not all(math.isfinite(float(x)) and float(x) > 0.0 for x in v):
                raise ParameterError(f"parameter '{name}' = {v}: needs 4 positive values (joint order)")
        if self.lockstep and not self.sim_time_mode:
            raise ParameterError("parameter 'lockstep' needs sim_time_mode: true (wall-clock mode cannot wait)")
        realtime = declare_realtime_priority(self)     # run_node applies it; checked here against the mode
        if realtime and self.sim_time_mode and not self.lockstep:
            raise ParameterError("parameter 'realtime_priority' needs wall-clock mode or lockstep: the free-running "
                                 "simulator never sleeps, and under SCHED_FIFO it would starve its core")
        try:
            if muscle_file:
                values["muscle"] = _muscle_dict(muscle_file)
            self.config = SimConfig.from_yaml(values)
            self.sim = ExoSim(self.config)
            limits = plant_limits(self.config.torque_limit, p_max, qd_max, damping)
            self.hop = LastHop(LastHopConfig(limits, timeout, stim_timeout, pw_max, i_max, f_max))
        except (ValueError, FileNotFoundError, OSError) as exc:
            raise ParameterError(str(exc)) from exc
        self.dt = self.sim.dt
        self.dt_ns = int(round(self.dt * 1e9))
        self.status_every = max(1, int(round(1.0 / (status_rate * self.dt))))
        # --- interfaces ----------------------------------------------------------------------------------------
        # publishers without the default QoS-event handlers: each one is a waitable the executor polls every tick
        pub = lambda t, n, q: self.create_publisher(  # noqa: E731
            t, n, q, event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
        self.pub_js = pub(JointState, "joint_states", SENSOR_QOS)
        self.pub_imu = pub(Imu, "imu", SENSOR_QOS)
        self.pub_feet = (pub(WrenchStamped, "foot_force/left", SENSOR_QOS),
                         pub(WrenchStamped, "foot_force/right", SENSOR_QOS))
        self.pub_status = pub(DriveStatus, "drive_status", COMMAND_QOS)
        self.pub_safety = pub(SafetyState, "safety_state", COMMAND_QOS)
        self.pub_diag = pub(DiagnosticArray, "diagnostics", COMMAND_QOS)
        self.pub_truth = pub(SimGroundTruth, "sim/ground_truth", TRUTH_QOS)
        self.pub_clock = pub(ClockMsg, "/clock", 10) if self.sim_time_mode else None
        self.create_subscription(JointTorqueCommand, "joint_torque_cmd", self._on_cmd, COMMAND_QOS)
        self.create_subscription(StimulationCommand, "stim_cmd", self._on_stim, COMMAND_QOS)
        self.create_subscription(Bool, "estop", self._on_estop, COMMAND_QOS)
        self.create_service(Trigger, "safety/reset", self._on_reset)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        # --- state ---------------------------------------------------------------------------------------------
        self.stats = TimingStats()
        self.sample = self.sim.reset()
        self.k = 0                          # index of the latest published sample
        self.sample_ns = 0                  # its stamp
        self.t0_ns = 0                      # wall mode: stamp of sample 0
        self._published_at: dict[int, float] = {}  # stamp -> monotonic publish time (recent samples)
        self._answered = False
        self._timed_out = False
        self._finished = False
        self._fall_logged = False
        self._last_diag_push = -math.inf
        self._recent_problems: dict[str, float] = {}
        self._status_key = None
        self._overruns = 0
        self._decision = None
        self._stim_why = ""
        self._wall0 = time.monotonic()
        self._wall_ref = self._wall0       # wall-clock mode: wall time at sim time 0 (moved on when it cannot keep up)
        self._cpu0 = time.process_time()
        self._next_progress = self.progress_period
        self._n_ticks = int(round(self.duration / self.dt)) if self.duration > 0.0 else 0
        self._msgs = self._make_messages()
        self._deadline = math.inf           # wall-clock mode: scheduled time of the next tick (monotonic)
        self._next = None                   # wall-clock mode: the next sample, stepped as soon as the answer came
        if not self.sim_time_mode:
            self.sample_ns = self.get_clock().now().nanoseconds
        self.create_timer(1.0 / diag_rate, self._publish_diagnostics, clock=self._steady)
        if self.sim_time_mode:
            # "step now": a steady timer re-armed whenever a step may happen (cancelled while lockstep waits)
            self._kick = self.create_timer(1e-5, self._on_kick, clock=self._steady, autostart=False)
            self._timeout_timer = self.create_timer(self.lockstep_timeout, self._on_lockstep_timeout,
                                                    clock=self._steady, autostart=False) if self.lockstep else None
        else:
            self._kick = None
        self._publish_sample()
        mode = ("simulated time, lockstep" if self.lockstep else "simulated time, free running") \
            if self.sim_time_mode else "wall-clock real time"
        self.get_logger().info(
            f"sim_node ready: {mode}, control {self.config.control_rate:g} Hz ({self.sim.substeps} substeps), "
            f"human {self.config.human_mode}, gait {self.config.gait}, seed {self.config.seed}, duration "
            f"{self.duration:g} s, {self.sim.muscle_status}")
        self._hold_until = time.monotonic() + self.start_delay
        self._last_hold_send = time.monotonic()
        self._met_since: float | None = None
        self._hold_limit = time.monotonic() + max(self.start_delay, self.start_wait)
        if self.start_delay > 0.0 or self.truth_subscribers > 0 or self.js_subscribers > 0 or \
                self.feet_subscribers > 0:
            self._hold = self.create_timer(0.02, self._maybe_start, clock=self._steady)
        else:
            self._start()

    def _maybe_start(self) -> None:
        """Leave the hold at t = 0 once start_delay has passed and the ground truth and the sensor topics have their
        subscribers (a recorder, or a node of a lockstep graph, that discovers the topics late would otherwise miss
        the start of the trial), or after start_wait."""
        now = time.monotonic()
        if now - self._last_hold_send >= 0.5:
            # re-send the first sample while holding: nodes that connect during the hold get it too (a lockstep
            # graph answers it only once all its nodes are connected)
            self._last_hold_send = now
            self._publish_sample(repeat=True)
        if now < self._hold_until:
            return
        short = [f"{want - have} {topic}" for topic, have, want in (
            ("sim/ground_truth", self.pub_truth.get_subscription_count(), self.truth_subscribers),
            ("joint_states", self.pub_js.get_subscription_count(), self.js_subscribers),
            ("foot_force/left", self.pub_feet[0].get_subscription_count(), self.feet_subscribers),
            ("foot_force/right", self.pub_feet[1].get_subscription_count(), self.feet_subscribers)) if have < want]
        if short and now < self._hold_limit:
            self._met_since = None
            return
        if not short:
            # the subscribers are there; the nodes behind them may have appeared just now, so give a recorder one
            # more discovery round (record: discovery_period 0.5 s) to subscribe to their topics too
            if self._met_since is None:
                self._met_since = now
            if now - self._met_since < 1.0 and now < self._hold_limit:
                return
        if short:
            self.get_logger().warn(f"starting without the expected subscriber(s) after {self.start_wait:g} s: "
                                   f"missing {', '.join(short)}")
        self._start()

    def _start(self) -> None:
        hold = getattr(self, "_hold", None)
        if hold is not None:
            hold.cancel()
            self.destroy_timer(hold)
            self._hold = None
        self._wall0 = self._wall_ref = time.monotonic()
        self._cpu0 = time.process_time()
        if self.sim_time_mode:
            if self.lockstep and self._answered:
                self._advance()
            elif self.lockstep:
                self._timeout_timer.reset()
            else:
                self._kick.reset()
        else:
            self._tick_timer = self.create_timer(self.dt, self._advance_wall)
            self._wall_ref = time.monotonic()      # the timer's grid starts now: tick k is due at _wall_ref + k dt

    # --- parameters -----------------------------------------------------------------------------------------------
    def _coerce_override(self, name: str, default) -> None:
        """An integer given for a float parameter (duration:=30) is taken as that float, not a type error."""
        ov = self._parameter_overrides.get(name)
        if ov is None:
            return
        v = ov.value
        if isinstance(default, float) and isinstance(v, int) and not isinstance(v, bool):
            self._parameter_overrides[name] = Parameter(name, value=float(v))
        elif isinstance(default, list) and default and isinstance(default[0], float) and isinstance(v, list) \
                and all(isinstance(x, int) and not isinstance(x, bool) for x in v):
            self._parameter_overrides[name] = Parameter(name, value=[float(x) for x in v])

    # --- messages -------------------------------------------------------------------------------------------------
    def _make_messages(self) -> dict:
        js = JointState()
        js.header.frame_id = self.frame_id
        js.name = list(JOINT_NAMES)
        imu = Imu()
        imu.header.frame_id = self.imu_frame
        feet = []
        for frame in ("left_foot", "right_foot"):
            w = WrenchStamped()
            w.header.frame_id = frame
            feet.append(w)
        status = DriveStatus()
        for i, name in enumerate(JOINT_NAMES):
            ds = DriveState()
            ds.joint, ds.node_id, ds.nmt_state = name, i + 1, 5   # NMT operational
            status.drives.append(ds)
        status.cycle_rate = 1.0 / self.dt
        status.bus_state = "active"
        return {"js": js, "imu": imu, "feet": feet, "truth": SimGroundTruth(), "clock": ClockMsg(),
                "status": status, "safety": SafetyState()}

    def _publish_sample(self, repeat: bool = False) -> None:
        s = self.sample
        stamp = to_time(self.sample_ns)
        m = self._msgs
        if self.pub_clock is not None and not repeat:
            m["clock"].clock = stamp
            self.pub_clock.publish(m["clock"])
        js = m["js"]
        js.header.stamp = stamp
        js.position = s.q.tolist()
        js.velocity = s.qd.tolist()
        js.effort = s.tau_joint.tolist()
        imu = m["imu"]
        imu.header.stamp = stamp
        imu.orientation.z, imu.orientation.w = pitch_quaternion(s.pitch)     # rotation about z by the pitch
        imu.angular_velocity.z = float(s.pitch_rate)
        for w, f in zip(m["feet"], (s.grf_left, s.grf_right)):
            w.header.stamp = stamp
            w.wrench.force.x = float(f[0])
            w.wrench.force.y = float(f[1])
        self._published_at[self.sample_ns] = time.monotonic()
        if len(self._published_at) > 64:
            del self._published_at[next(iter(self._published_at))]
        self.pub_js.publish(js)
        self.pub_imu.publish(imu)
        self.pub_feet[0].publish(m["feet"][0])
        self.pub_feet[1].publish(m["feet"][1])
        if repeat:
            return
        self._publish_truth(stamp)
        dec = self._decision
        key = (dec.level, dec.reasons, self.hop.estop_latched) if dec is not None else None
        if self.k % self.status_every == 0 or key != self._status_key:
            self._status_key = key
            self._publish_status(stamp)

    def _publish_truth(self, stamp) -> None:
        tr = self.sim.truth
        msg = self._msgs["truth"]
        msg.header.stamp = stamp
        msg.interaction_torque = tr.interaction_torque
        msg.human_torque = tr.human_torque
        msg.motor_torque = tr.motor_torque
        msg.friction_torque = tr.friction_torque
        msg.muscle_torque = tr.muscle_torque
        msg.grf_left = tr.grf_left
        msg.grf_right = tr.grf_right
        msg.left_contact = tr.left_contact
        msg.right_contact = tr.right_contact
        msg.alpha = float(tr.alpha)
        msg.q = tr.q
        msg.v = tr.v
        msg.gait_phase = float(tr.gait_phase)
        msg.events = int(tr.events)
        msg.fallen = bool(tr.fallen)
        self.pub_truth.publish(msg)

    def _publish_status(self, stamp) -> None:
        dec = self._decision
        estop = self.hop.estop_latched
        msg = self._msgs["status"]
        msg.header.stamp = stamp
        for ds in msg.drives:
            ds.statusword = _STATUSWORD_QUICK_STOP if estop else _STATUSWORD_OPERATION_ENABLED
            ds.cia402_state = DriveState.QUICK_STOP_ACTIVE if estop else DriveState.OPERATION_ENABLED
        self.pub_status.publish(msg)
        s = self._msgs["safety"]
        s.header.stamp = stamp
        if dec is None:
            s.level = SafetyState.OK
        else:
            s.level = int(dec.level)
            s.reasons = list(dec.reasons) + ([self._stim_why] if self._stim_why else [])
        s.estop_latched = estop
        self.pub_safety.publish(s)

    def _publish_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = to_time(self.sample_ns)
        dec = self._decision
        safety = DiagnosticStatus(name="sim_node: safety", hardware_id="exo_sim")
        now = time.monotonic()
        for text, seen in list(self._recent_problems.items()):
            if now - seen > 2.0:
                del self._recent_problems[text]
        reasons = list(dec.reasons) if dec is not None else []
        if self._stim_why:
            reasons.append(self._stim_why)
        reasons += list(self._recent_problems)     # rejected inputs of the last 2 s, even if already replaced
        level = int(dec.level) if dec is not None else 0
        safety.level = DiagnosticStatus.OK if level == 0 and not reasons else \
            DiagnosticStatus.WARN if level <= 1 else DiagnosticStatus.ERROR
        safety.message = "; ".join(dict.fromkeys(reasons)) or "ok"
        safety.values = [KeyValue(key="rejected_commands", value=str(self.hop.rejected_commands)),
                         KeyValue(key="rejected_stim_commands", value=str(self.hop.rejected_stims)),
                         KeyValue(key="estop_latched", value=str(self.hop.estop_latched).lower())]
        timing = DiagnosticStatus(name="sim_node: timing", hardware_id="exo_sim")
        fig = self._figures()
        timing.level = DiagnosticStatus.OK if fig["missed_ticks"] == 0 else DiagnosticStatus.WARN
        timing.message = (f"{fig['missed_ticks']} missed of {fig['counted_ticks']} ticks ({fig['deadline_missed']} "
                          f"deadlines), latency median "
                          f"{fig['latency_median_ms']:.2f} ms, {fig['real_time_factor']:.2f}x real time")
        timing.values = [KeyValue(key=k, value=_fmt(v)) for k, v in fig.items()]
        plant = DiagnosticStatus(name="sim_node: plant", hardware_id="exo_sim")
        plant.level = DiagnosticStatus.ERROR if self.sim.fallen else DiagnosticStatus.OK
        plant.message = "fallen (trial failed)" if self.sim.fallen else "ok"
        plant.values = [KeyValue(key="heel_strikes_left", value=str(self.sim.heel_strikes[0])),
                        KeyValue(key="heel_strikes_right", value=str(self.sim.heel_strikes[1])),
                        KeyValue(key="muscle", value=self.sim.muscle_status)]
        arr.status = [safety, timing, plant]
        self.pub_diag.publish(arr)

    def _figures(self) -> dict[str, float]:
        fig = self.stats.figures()
        wall = max(time.monotonic() - self._wall0, 1e-9)
        fig["sim_time"] = self.sim.t
        fig["wall_time"] = wall
        fig["real_time_factor"] = self.sim.t / wall
        fig["cpu_real_time_factor"] = self.sim.t / max(time.process_time() - self._cpu0, 1e-9)
        fig["heel_strikes_left"], fig["heel_strikes_right"] = self.sim.heel_strikes
        if not self.sim_time_mode:
            fig["overruns"] = self._overruns
        return fig

    # --- inputs ---------------------------------------------------------------------------------------------------
    def _now(self) -> float:
        """Clock of the watchdogs: simulated time of the latest sample, or monotonic wall time."""
        return self.sim.t if self.sim_time_mode else time.monotonic()

    def _on_cmd(self, msg: JointTorqueCommand) -> None:
        problems = self.hop.command(msg.name, msg.torque, self._now())
        if problems:
            text = "; ".join(problems)
            now = time.monotonic()
            if now - self._recent_problems.get(text, -math.inf) > 1.0:   # each distinct problem once a second
                self.get_logger().warning(f"joint_torque_cmd from '{msg.source}': {text}")
            self._recent_problems[text] = now
            self._push_diagnostics()
            return
        st = self.stats
        ns = time_ns(msg.header.stamp)
        if ns == self.sample_ns:
            if not self._answered:
                self._answered = True
                st.armed = True
                now = time.monotonic()
                sent = self._published_at.get(ns)
                if sent is not None:
                    st.latency.append(now - sent)
                if now > self._deadline:
                    st.late_answers += 1
                if not self.sim_time_mode and not self._finished:
                    self._next = self._step()   # step now: the sample goes out on time at the next tick
                if self.lockstep and not self._finished and getattr(self, "_hold", None) is None:
                    self._timeout_timer.cancel()
                    self._advance()      # (an answer during the hold at t = 0 is kept: _start steps on it)
        else:
            st.armed = True
            if ns in self._published_at:
                st.late += 1

    def _on_stim(self, msg: StimulationCommand) -> None:
        ch = msg.channels
        problems = self.hop.stim([c.name for c in ch], [c.pulse_width for c in ch], [c.current for c in ch],
                                 [c.frequency for c in ch], bool(msg.stop), self._now())
        if problems:
            text = "; ".join(problems)
            self._recent_problems[text] = time.monotonic()
            self.get_logger().warning(f"stim_cmd: {text}")
            self._push_diagnostics()

    def _on_estop(self, msg: Bool) -> None:
        was = self.hop.estop_latched
        self.hop.estop(bool(msg.data))
        if self.hop.estop_latched and not was:
            self.get_logger().error("e-stop: zero torque and stimulation off, latched until safety/reset")
            self._push_diagnostics()

    def _on_reset(self, request, response):
        response.success, response.message = self.hop.reset()
        self.get_logger().info(f"safety/reset: {response.message}")
        return response

    def _push_diagnostics(self) -> None:
        now = time.monotonic()
        if now - self._last_diag_push > 0.05:
            self._last_diag_push = now
            self._publish_diagnostics()

    # --- the loop -------------------------------------------------------------------------------------------------
    def _advance_wall(self) -> None:
        """Wall-clock mode: one tick per timer call, plus catch-up ticks while the sim lags the wall clock."""
        for _ in range(self.max_catch_up):
            if self._finished:
                return
            self._tick()
            behind = (time.monotonic() - self._wall_ref) - self.sim.t
            if behind < self.dt:
                return
        if behind > 10 * self.dt:     # cannot keep up: give up the lag rather than run in bursts
            self._overruns += 1
            self._wall_ref += behind - self.dt

    def _advance(self) -> None:
        """Simulated-time mode: step as soon as allowed (guard condition; lockstep waits for the answer)."""
        if self._finished:
            return
        if self.lockstep:
            if not (self._answered or self._timed_out):
                return
            self._tick()
            if self._finished:
                return
            if not self.stats.armed and time.monotonic() - self._wall0 >= self.start_wait \
                    and self.count_publishers("joint_torque_cmd") == 0:
                self._timed_out = True      # nobody to wait for: run on, look again next tick
                self._kick.reset()
            else:
                self._timeout_timer.reset()
            return
        # free running: a few ticks per executor round (~2 ms wall), then let the executor take the inputs
        end = time.monotonic() + 0.002
        while not self._finished:
            self._tick()
            if time.monotonic() > end:
                break
        if self._finished:
            self._kick.cancel()

    def _on_kick(self) -> None:
        if self.lockstep:
            self._kick.cancel()
        self._advance()

    def _on_lockstep_timeout(self) -> None:
        if self._finished or self._answered:
            self._timeout_timer.cancel()
            return
        if not self.stats.armed and time.monotonic() - self._wall0 < self.start_wait:
            self._publish_sample(repeat=True)   # nobody has answered yet: discovery may still be going on
            return
        self._timeout_timer.cancel()
        self._timed_out = True
        self._advance()

    def _tick(self) -> None:
        st = self.stats
        if st.armed:
            st.counted += 1
            if not self._answered:
                st.missed += 1
        # wall-clock mode: the plant was stepped when the answer came, so the sample goes out at the tick itself
        nxt, self._next = self._next, None
        self.sample, self._decision, self._stim_why = nxt if nxt is not None else self._step()
        st.ticks += 1
        self.k += 1
        if self.sim_time_mode:
            self.sample_ns = self.k * self.dt_ns
        else:
            self.sample_ns = self.get_clock().now().nanoseconds
        self._answered = False
        self._timed_out = False
        if not self.sim_time_mode:
            self._deadline = self._wall_ref + self.sim.t + self.dt
        self._publish_sample()
        if self.sim.fallen and not self._fall_logged:
            self._fall_logged = True
            self.get_logger().error(f"the plant has fallen at t = {self.sim.t:.2f} s (trial failed); "
                                    "simulation continues")
        if self.progress_period > 0.0 and self.sim.t >= self._next_progress - 1e-9:
            self._next_progress += self.progress_period
            self._log_progress()
        if self._n_ticks and self.k >= self._n_ticks:
            self._finished = True
            if self._timeout_timer_exists():
                self._timeout_timer.cancel()
            self._publish_diagnostics()
            self.get_logger().info(f"duration {self.duration:g} s reached: exiting")
            self.context.try_shutdown()

    def _step(self):
        """The plant's next sample under the last hop's decision on the latest command: (sample, decision, why the
        stimulation is off). In wall-clock mode this runs when the answer to the current sample arrives (the
        command, and a stop or e-stop received before then, act on the step as they would at the tick; one that
        arrives after it acts one step later), else at the tick."""
        now = self._now()
        dec = self.hop.decide(self.sample.qd, now)
        stim, why = self.hop.stim_decide(now)
        return self.sim.step(dec.torque, stim), dec, why

    def _timeout_timer_exists(self) -> bool:
        return self.sim_time_mode and self.lockstep

    def _log_progress(self) -> None:
        f = self._figures()
        self.get_logger().info(
            f"sim {f['sim_time']:.1f} s, {f['real_time_factor']:.2f}x real time, heel strikes L "
            f"{f['heel_strikes_left']} R {f['heel_strikes_right']}, missed ticks {f['missed_ticks']}/"
            f"{f['counted_ticks']}, latency median {f['latency_median_ms']:.2f} ms p99 {f['latency_p99_ms']:.2f} ms")

    def close(self) -> None:
        """Print the summary line (the graph benchmark parses it)."""
        f = self._figures()
        print("sim_node summary: " + " ".join(f"{k}={_fmt(v)}" for k, v in f.items()), flush=True)


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.4g}"


def _muscle_dict(path: str) -> dict:
    import yaml  # noqa: PLC0415

    with open(path, encoding="utf-8") as fh:
        doc = yaml.safe_load(fh) or {}
    if isinstance(doc, dict) and "muscle" in doc:
        return dict(doc["muscle"])
    for v in (doc.values() if isinstance(doc, dict) else ()):
        if isinstance(v, dict) and "muscle" in (v.get("ros__parameters") or {}):
            return dict(v["ros__parameters"]["muscle"])
    raise ValueError(f"muscle_file {path}: no 'muscle' mapping found")


def main(args=None) -> int:
    return run_node(SimNode, args, executor="events")


if __name__ == "__main__":
    sys.exit(main())
