"""System test of config/launch/admittance_walk.launch.yaml (installed executables, own ROS_DOMAIN_ID): the walking
graph with the admittance-shaping hips runs briefly in simulated-time lockstep and records a bag in which
- every joint_torque_cmd comes from the admittance node and names only the two hips, one per sample;
- the hips really get the controller's torque in swing, and none in stance (the launch file's default gating:=swing,
  from gait_state_node's gait_state): the left leg stands for the whole 2 s (the trial starts at its heel strike)
  and its hip gets exactly zero motor torque, the right leg swings from ~0.7 s and its hip is driven;
- gait_state is recorded with the right leg in swing at some point, and the node reports gating swing;
- the knees, never commanded, are at zero motor torque in the ground truth, except the last hop's damping beyond
  the knee velocity limit (which acts against the motion);
- nothing faulted: no fall, the sim's safety state never SAFE_STATE or ESTOP, no ERROR diagnostics, the admittance
  node never tripped."""

import math
import time

import numpy as np
import pytest

pytestmark = pytest.mark.system

DURATION = 2.0          # [s] simulated (the lockstep graph runs 0.1-0.6x real time on a loaded 2-core machine)
VELOCITY_LIMIT = 3.0    # [rad/s] config/params/sim.yaml velocity_limit


def _exe(pkg, name):
    from exo_tools.core.procs import installed_executable
    try:
        return installed_executable(pkg, name)
    except FileNotFoundError as exc:
        pytest.skip(f"{exc}: run ros_ws/setup.sh")


def test_admittance_walk_graph_bag(graph, graph_env, tmp_path):
    from exo_tools.core.bag import read_bag
    from exo_tools.core.launch_file import find_launch_file

    try:
        find_launch_file("exo_config", "admittance_walk.launch.yaml")
    except Exception as exc:  # not installed yet
        pytest.skip(f"admittance_walk.launch.yaml not installed ({exc}): run ros_ws/setup.sh")
    bag = tmp_path / "bag"
    proc = graph.start("launch", [str(_exe("exo_tools", "launch")), "exo_config", "admittance_walk.launch.yaml",
                                  f"bag:={bag}", f"duration:={DURATION}", "start_delay:=3.0", "enabled:=true"],
                       env=graph_env)
    deadline = time.monotonic() + 55.0
    while proc.alive() and time.monotonic() < deadline:
        time.sleep(0.25)
    assert not proc.alive(), f"the graph did not finish {DURATION} s in time: {proc.lines[-15:]}"
    assert proc.poll() == 0, f"launch failed: {proc.lines[-15:]}"
    assert (bag / "metadata.yaml").is_file(), f"no bag: {proc.lines[-15:]}"

    truth, cmds, safety, errors, states, gating, gait = [], [], [], [], set(), set(), []
    for m in read_bag(bag):
        msg = m.msg
        if m.topic == "/sim/ground_truth":
            truth.append(msg)
        elif m.topic == "/joint_torque_cmd":
            cmds.append(msg)
        elif m.topic == "/gait_state":
            gait.append(msg)
        elif m.topic == "/safety_state":
            safety.append(int(msg.level))
        elif m.topic == "/diagnostics":
            for st in msg.status:
                level = int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level)
                if level >= 2:
                    errors.append(f"{st.name}: {st.message}")
                if "admittance" in st.name:
                    states.update(kv.value for kv in st.values if kv.key == "state")
                    gating.update(kv.value for kv in st.values if kv.key == "gating")
    n = int(round(DURATION / 0.003))
    assert len(truth) >= 0.9 * n, f"{len(truth)} ground-truth samples of {n}"
    # hip-only commands from the admittance node, about one per sample (lockstep)
    assert len(cmds) >= 0.9 * len(truth), f"{len(cmds)} commands for {len(truth)} samples"
    assert all(list(c.name) == ["left_hip", "right_hip"] for c in cmds), {tuple(c.name) for c in cmds}
    assert {c.source for c in cmds} == {"admittance"}
    stamps = [c.header.stamp.sec * 10**9 + c.header.stamp.nanosec for c in cmds]
    truth_stamps = {t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in truth}
    assert sum(s in truth_stamps for s in stamps) >= 0.9 * len(cmds), "commands not stamped with the samples"
    # swing gating: the right (swinging) hip gets the law's torque (enable ramp 1 s), the left (standing) hip none;
    # the knees zero apart from the velocity-limit damping
    motor = np.array([t.motor_torque for t in truth])
    v = np.array([t.v for t in truth])
    left_contact = np.array([t.left_contact for t in truth])
    right_contact = np.array([t.right_contact for t in truth])
    t_s = np.array([t.header.stamp.sec + t.header.stamp.nanosec * 1e-9 for t in truth])
    assert gating == {"swing"}, gating
    # (the first sample, at t = 0, has no load yet: FLIGHT, held for the machine's 150 ms dwell; skip 0.2 s)
    walking = [g for g in gait if g.header.stamp.sec + g.header.stamp.nanosec * 1e-9 > 0.2]
    assert walking and any(not g.right_stance for g in walking) and all(g.left_stance for g in walking), \
        "gait_state: the right leg never swung or the left leg left the ground"
    assert left_contact.all(), "the left foot left the ground in the first 2 s"
    assert np.all(motor[:, 0] == 0.0), f"stance (left) hip driven: {np.abs(motor[:, 0]).max():.3g} N m"
    right_swing = (~right_contact) & (t_s > 0.5)
    assert right_swing.any() and np.abs(motor[right_swing, 2]).max() > 0.5, "no admittance torque in the swing"
    assert np.abs(motor[:, [0, 2]]).max() <= 40.0 + 1e-9
    for j, vi in ((1, 4), (3, 6)):
        knee_v = v[:, vi]
        fast = np.abs(knee_v) > VELOCITY_LIMIT - 0.2
        near = fast | np.roll(fast, 1) | np.roll(fast, 2)            # the last hop acts on the previous sample
        assert np.all(motor[~near, j] == 0.0), f"knee {j}: non-zero motor torque below the velocity limit"
        assert np.all(motor[near, j] * knee_v[near] <= 1e-9), f"knee {j}: torque along the motion"
    # nothing faulted
    assert not any(t.fallen for t in truth)
    assert safety and max(safety) <= 1, f"sim safety level reached {max(safety)}"
    assert not errors, errors
    assert states and not states & {"tripped", "fault"}, states
    assert all(math.isfinite(x) for c in cmds for x in c.torque)
