"""Graph trials: the real node graph (launch runner + config/launch/wecc_trial.launch.yaml) recorded to a bag, and
the bag turned into the same TrialLog the batch trials produce, so one scoring code serves both.

Each trial runs as its own process group with its own ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST;
the launch runner is always stopped (SIGINT -> SIGTERM -> SIGKILL, by PID), also on errors and Ctrl-C.

Bag -> log: rows are the joint_states samples (header stamp = sample time); imu, foot forces, ground truth, gait
state, estimate, desired torque and command are matched to a row by their header stamp (every node stamps its
output with the stamp of the sample it was computed from). A sample the recorder did not get is a missing row; a
matched message missing for a row leaves that row's value invalid (NaN estimate) or zero (command), and the count
is reported. Expected sources of a batch-vs-graph difference: in wall-time mode, timing jitter changes which
estimate/command a tick uses (a late message means the controller works on an older estimate) and lost messages
on best-effort topics; in sim-time lockstep mode the graph should follow the batch chain tick for tick, except
where the nodes' latency differs from the pipeline's one-hop model.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .protocol import TrialSpec
from .trial import TrialLog, derive, empty_arrays

JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
#: bump when log_from_bag changes: finished graph trials are then converted again from their bags
CONVERTER_VERSION = 3
TOPICS = ("/joint_states", "/imu", "/foot_force/left", "/foot_force/right", "/sim/ground_truth", "/gait_state",
          "/interaction_torque", "/interaction_torque_desired", "/joint_torque_cmd")


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def log_from_bag(bag: str | Path, spec: TrialSpec | None = None, dt: float = 0.003) -> TrialLog:
    """Read a wecc_trial bag into a TrialLog (rows = joint_states samples); raises ValueError on an unusable bag."""
    from exo_common.sensor_io import imu_pitch, joint_state_arrays
    from exo_tools.core.bag import read_bag

    by_topic: dict[str, dict[int, Any]] = {t: {} for t in TOPICS}
    first_rec = None
    for m in read_bag(bag, TOPICS):
        if m.topic in by_topic:
            by_topic[m.topic][_stamp(m.msg)] = m.msg
            first_rec = m.t_ns if first_rec is None else first_rec
    js = by_topic["/joint_states"]
    truth = by_topic["/sim/ground_truth"]
    if len(js) < 10 or len(truth) < 10:
        raise ValueError(f"bag {bag}: only {len(js)} joint_states and {len(truth)} ground-truth samples")
    # rows: every tick seen on the reliable ground-truth topic or on joint_states (best effort, may drop)
    stamps = np.array(sorted(set(js) | set(truth)), dtype=np.int64)
    n = stamps.size
    a = empty_arrays(n)
    t0 = stamps[0]
    a["t"][:] = (stamps - t0) * 1e-9 if stamps[0] > 10**15 else stamps * 1e-9   # wall stamps: relative time
    missing = {t: 0 for t in TOPICS}
    a["est"][:] = np.nan
    for i, st in enumerate(stamps):
        jm = js.get(st)
        arrays = joint_state_arrays(jm) if jm is not None else "missing"
        if isinstance(arrays, str):
            if jm is not None:
                raise ValueError(f"bag {bag}, joint_states at {st} ns: {arrays}")
            missing["/joint_states"] += 1      # lost by the recorder: no sensor sample, no paper estimate here
            a["q5"][i] = a["qd5"][i] = np.nan
            a["tau_joint"][i] = np.nan
        else:
            a["q5"][i, 1:], a["qd5"][i, 1:], a["tau_joint"][i] = arrays
        imu = by_topic["/imu"].get(st)
        pr = imu_pitch(imu) if imu is not None else "missing"
        if not isinstance(pr, str):
            a["q5"][i, 0], a["qd5"][i, 0] = pr
        else:
            missing["/imu"] += 1
        for topic, key in (("/foot_force/left", "grf_left"), ("/foot_force/right", "grf_right")):
            w = by_topic[topic].get(st)
            if w is not None:
                a[key][i] = (w.wrench.force.x, w.wrench.force.y)
            else:
                missing[topic] += 1
        g = by_topic["/sim/ground_truth"].get(st)
        if g is not None:
            a["true_q5"][i] = np.asarray(g.q)[2:]
            a["true_v5"][i] = np.asarray(g.v)[2:]
            a["true_tau_int"][i] = g.interaction_torque
            a["true_grf_left"][i] = g.grf_left
            a["true_grf_right"][i] = g.grf_right
            a["true_contact"][i] = (g.left_contact, g.right_contact)
            a["true_alpha"][i] = g.alpha
            a["events"][i] = g.events
            a["gait_phase"][i] = g.gait_phase
            a["motor"][i] = g.motor_torque
        else:
            missing["/sim/ground_truth"] += 1
            a["true_tau_int"][i] = np.nan
        gs = by_topic["/gait_state"].get(st)
        a["gait_state"][i] = -1 if gs is None else int(gs.state)
        missing["/gait_state"] += gs is None
        e = by_topic["/interaction_torque"].get(st)
        if e is not None and e.valid:
            a["est"][i] = e.torque
            a["est_valid"][i] = True
        missing["/interaction_torque"] += e is None
        d = by_topic["/interaction_torque_desired"].get(st)
        if d is not None and d.valid:
            a["desired"][i] = d.torque
        else:
            a["desired"][i] = np.nan    # unknown tau*: the rendering metric leaves the row out (not tau* = 0)
        missing["/interaction_torque_desired"] += d is None
        c = by_topic["/joint_torque_cmd"].get(st)
        if c is not None:
            for name, tq in zip(c.name, c.torque):
                if name in JOINTS:
                    a["cmd"][i, JOINTS.index(name)] = tq
        else:
            missing["/joint_torque_cmd"] += 1
    # ground-truth gaps: hold the last value so the phase masks stay defined, the metric ignores NaN torque
    span = (stamps[-1] - stamps[0]) * 1e-9
    expected = int(round(span / dt)) + 1
    meta = {"spec": spec.to_dict() if spec else {}, "trial_id": spec.trial_id if spec else Path(bag).name,
            "digest": spec.digest() if spec else "", "source": "graph", "dt": dt, "rows": n,
            "fallen": bool(by_topic["/sim/ground_truth"] and any(g.fallen for g in by_topic["/sim/ground_truth"]
                                                                 .values())),
            "lost_samples": max(0, expected - n) + missing["/joint_states"], "missing": missing,
            "converter": CONVERTER_VERSION,
            "cmd_matched": 1.0 - missing["/joint_torque_cmd"] / n,
            "time_mode": "sim" if stamps[0] < 10**15 else "wall", "bag": str(bag)}
    return TrialLog(a, meta)


@dataclass
class GraphReport:
    done: list[str]
    skipped: list[str]
    failed: dict[str, str]
    interrupted: bool


def launch_args(spec: TrialSpec, bag: Path, sim_time: bool) -> list[str]:
    return [f"bag:={bag}", f"controller:={spec.controller}", f"mode:={spec.mode}",
            f"estimator_mode:={'simplified' if spec.controller == 'simplified' else 'whole_body'}",
            f"drives_enabled:={'false' if spec.controller == 'no_drive' else 'true'}",
            f"duration:={spec.duration:g}", f"seed:={spec.seed}", f"sim_time:={'true' if sim_time else 'false'}"]


def graph_finished(directory: Path, spec: TrialSpec) -> bool:
    """The trial's log exists for this spec; an older converter's log is converted again from the kept bag."""
    j = directory / "trial.json"
    if not (j.is_file() and (directory / "trial.npz").is_file()):
        return False
    try:
        meta = json.loads(j.read_text())
    except (OSError, ValueError):
        return False
    if meta.get("digest") != spec.digest():
        return False
    if meta.get("converter") != CONVERTER_VERSION and (directory / "bag" / "metadata.yaml").is_file():
        log = log_from_bag(directory / "bag", spec)
        log.meta.update({k: meta[k] for k in ("wall_time", "timed_out", "exit_code", "realtime_factor") if k in meta})
        derive(log)
        log.save(directory, "trial")
    return True


def run_graph_trial(spec: TrialSpec, directory: Path, sim_time: bool, timeout: float,
                    out: Any = None) -> TrialLog:
    """Launch the graph for ``spec``, wait for the simulator to finish (or ``timeout``), stop everything, read the
    bag. The bag directory is recreated (the recorder refuses an existing one)."""
    import shutil

    from exo_tools.core.procs import ProcessGroup, installed_executable, ros_env, unique_domain_id

    out = sys.stderr if out is None else out
    directory.mkdir(parents=True, exist_ok=True)
    bag = directory / "bag"
    if bag.exists():
        shutil.rmtree(bag)
    launcher = installed_executable("exo_tools", "launch")
    cmd = [str(launcher), "exo_config", "wecc_trial.launch.yaml"] + launch_args(spec, bag, sim_time)
    log_path = directory / "launch.log"
    t0 = time.monotonic()
    with open(log_path, "w", encoding="utf-8") as logf, ProcessGroup(out=logf) as group:
        runner = group.start("launch", cmd, ros_env(unique_domain_id()))
        last = 0.0
        while runner.alive() and time.monotonic() - t0 < timeout:
            time.sleep(0.5)
            el = time.monotonic() - t0
            if el - last >= 10.0:
                last = el
                out.write(f"  graph {spec.trial_id}: {el:.0f} s wall\n")
                out.flush()
        timed_out = runner.alive()
        code = runner.stop(grace=15.0)
    wall = time.monotonic() - t0
    if not (bag / "metadata.yaml").is_file() and not list(bag.glob("*.mcap")):
        raise RuntimeError(f"graph trial {spec.trial_id}: no bag written (exit {code}); see {log_path}")
    log = log_from_bag(bag, spec)
    log.meta.update({"wall_time": wall, "timed_out": timed_out, "exit_code": code,
                     "realtime_factor": float(log["t"][-1]) / max(wall, 1e-9)})
    derive(log)
    return log


def sim_time_available() -> bool:
    """True when the installed sim_node declares a sim-time mode (checked in its params file)."""
    try:
        from exo_control.core.pipeline import load_node_params

        return "sim_time_mode" in load_node_params("sim")
    except (OSError, ValueError, FileNotFoundError):
        return False


def run_graph_trials(specs: Sequence[TrialSpec], out_dir: Path, cfg: Any, force: bool = False,
                     out: Any = None) -> GraphReport:
    """Run the graph trials one after the other (each is a whole graph on the 2 cores), with resume."""
    out = sys.stderr if out is None else out
    mode = cfg.graph_time_mode
    sim_time = sim_time_available() if mode == "auto" else mode == "sim"
    done, skipped, failed = [], [], {}
    for k, spec in enumerate(specs):
        d = Path(out_dir) / spec.trial_id
        if not force and graph_finished(d, spec):
            skipped.append(spec.trial_id)
            continue
        out.write(f"[{k + 1}/{len(specs)}] graph trial {spec.trial_id} ({'sim' if sim_time else 'wall'} time, "
                  f"{spec.duration:g} s)\n")
        out.flush()
        try:
            timeout = max(120.0, cfg.graph_timeout_factor * spec.duration + 60.0)
            log = run_graph_trial(spec, d, sim_time, timeout=timeout, out=out)
            log.save(d, "trial")
            done.append(spec.trial_id)
            out.write(f"  done: {log.n} samples, lost {log.meta['lost_samples']}, commands matched "
                      f"{log.meta['cmd_matched']:.1%}, {log.meta['realtime_factor']:.2f}x real time\n")
        except KeyboardInterrupt:
            return GraphReport(done, skipped, failed, True)
        except (RuntimeError, ValueError, OSError, FileNotFoundError) as exc:
            failed[spec.trial_id] = str(exc)
            out.write(f"  FAILED: {exc}\n")
    return GraphReport(done, skipped, failed, False)
