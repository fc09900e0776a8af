"""System test (installed executables, own ROS_DOMAIN_ID): in simulated-time lockstep the node graph (simulator,
gait-state machine, estimator, haptic renderer, WECC, recorder; config/launch/wecc_trial.launch.yaml) computes the
same commands as the headless batch trial with the same seed (bit for bit), because every node waits for the
inputs of its sample (``input_sync: exact``), whatever order DDS delivers the topics in, and the batch applies the
same last-hop limits and reads the same stamps and imu quaternion."""

from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.system, pytest.mark.slow]


def _read(bag: Path):
    from rosbags.highlevel import AnyReader

    cmds, truth, late = {}, {}, {}
    with AnyReader([bag]) as r:
        cons = [c for c in r.connections if c.topic in ("/joint_torque_cmd", "/sim/ground_truth", "/diagnostics")]
        for c, _, raw in r.messages(connections=cons):
            m = r.deserialize(raw, c.msgtype)
            if c.topic == "/diagnostics":
                for st in m.status:
                    for kv in st.values:
                        if kv.key.startswith("sync_late"):
                            late[st.name] = kv.value
                continue
            stamp = round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 4)
            if c.topic == "/joint_torque_cmd":
                cmds[stamp] = np.array(m.torque)
            else:
                truth[stamp] = np.array(m.interaction_torque)
    return cmds, truth, late


def test_lockstep_graph_computes_what_the_batch_computes(graph, graph_env, tool, tmp_path):
    from exo_control.evaluation.protocol import TrialSpec
    from exo_control.evaluation.trial import run_batch_trial

    duration, seed = 3.0, 4
    bag = tmp_path / "bag"
    runner = graph.start("launch", [tool("launch"), "exo_config", "wecc_trial.launch.yaml", f"bag:={bag}",
                                    "controller:=wecc", "mode:=rendering", f"duration:={duration}", f"seed:={seed}"],
                         env=graph_env)
    assert runner.proc.wait(timeout=300) == 0, "\n".join(runner.lines[-30:])
    cmds, truth, late = _read(bag)
    assert late and all(v == "0" for v in late.values()), late       # no node ran on a late input

    log = run_batch_trial(TrialSpec("nominal", "wecc", "rendering", seed, duration, 0.0))
    t = np.round(log.arrays["t"], 4)
    rows = [i for i, ti in enumerate(t) if ti in cmds and ti in truth]
    assert len(rows) > 0.95 * t.size, (len(rows), t.size)            # the bag holds the whole trial
    cmd_err = np.array([np.abs(cmds[t[i]] - log.arrays["cmd"][i]).max() for i in rows])
    truth_err = np.array([np.abs(truth[t[i]] - log.arrays["true_tau_int"][i]).max() for i in rows])
    bad = np.flatnonzero((cmd_err > 1e-9) | (truth_err > 1e-9))   # the batch feeds the controllers what the
    #                                                                  messages carry: bit for bit the same
    assert float(np.abs(log.arrays["cmd"]).max()) > 1.0              # the controller did drive the joints
    assert bad.size == 0, (f"{bad.size} of {len(rows)} samples differ, first at t = {t[rows[bad[0]]]:.3f} s: "
                           f"command {cmd_err[bad[0]]:.3g} Nm, true interaction torque {truth_err[bad[0]]:.3g} Nm")
