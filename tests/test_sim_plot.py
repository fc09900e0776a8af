"""plot_gait_cycle on a small bag recorded in the test (sim_node + exo_tools record: sim/ground_truth and
joint_states): one PNG of one gait cycle, and clear errors for bags it cannot plot."""

import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.system

ROOT = Path(__file__).resolve().parent.parent


def _exe(pkg, name):
    from exo_tools.core.procs import installed_executable
    try:
        return installed_executable(pkg, name)
    except FileNotFoundError as exc:
        pytest.skip(f"{exc}: run ros_ws/setup.sh")


def _wait(pred, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not pred():
        time.sleep(0.05)
    return pred()


@pytest.fixture(scope="module")
def walk_bag(tmp_path_factory):
    """4.2 s of simulated walking with a 1.5 s gait cycle: left heel strikes at 1.5, 3.0 (and 4.5 s: outside)."""
    from exo_tools.core.procs import ProcessGroup, ros_env, unique_domain_id

    bag = tmp_path_factory.mktemp("plot") / "walk_bag"
    env = ros_env(unique_domain_id())
    with ProcessGroup() as g:
        rec = g.start("recorder", [_exe("exo_tools", "record"), "--ros-args", "-p", f"output:={bag}",
                                   "-p", "topics:=[sim/ground_truth, joint_states]", "-p", "discovery_period:=0.1"],
                      env=env)
        assert rec.wait_for_line("recording into", 60.0), rec.lines[-10:]
        sim = g.start("sim_node", [_exe("exo_sim", "sim_node"), "--ros-args", "--params-file",
                                   ROOT / "config/params/sim.yaml", "-p", "sim_time_mode:=true", "-p", "duration:=4.2",
                                   "-p", "gait_cycle:=1.5", "-p", "start_delay:=2.0", "-p", "drives_enabled:=false",
                                   "-p", "truth_subscribers:=1"],
                      env=env)
        assert _wait(lambda: sim.poll() is not None, 120.0), "sim_node did not finish"
        assert sim.finish() == 0, sim.lines[-10:]
        time.sleep(1.0)           # the recorder takes the last reliable ground-truth messages
    assert (bag / "metadata.yaml").is_file()
    return bag


def test_plot_one_gait_cycle_from_a_recorded_bag(walk_bag, tmp_path):
    import subprocess

    import numpy as np
    from exo_sim.core.gait_cycle_plot import cycles
    from exo_sim.nodes.plot_gait_cycle import read_series

    truth, measured = read_series(walk_bag)
    assert measured is not None and measured.t.size > 100
    assert truth.t.size > 1000 and np.all(np.diff(truth.t) > 0)
    cyc = cycles(truth)
    assert len(cyc) >= 1
    assert all(b - a == pytest.approx(1.5, abs=0.15) for a, b in cyc), cyc     # one per gait cycle
    out = tmp_path / "cycle.png"
    r = subprocess.run([str(_exe("exo_sim", "plot_gait_cycle")), str(walk_bag), "--output", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "wrote" in r.stdout and out.is_file()
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20000


def test_plot_errors_are_clear(walk_bag, tmp_path):
    import subprocess

    exe = str(_exe("exo_sim", "plot_gait_cycle"))
    r = subprocess.run([exe, str(tmp_path / "missing"), "--output", str(tmp_path / "x.png")], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "does not exist" in r.stderr
    r = subprocess.run([exe, str(walk_bag), "--output", str(tmp_path / "x.png"), "--cycle", "7"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "cycle 7 does not exist" in r.stderr
    r = subprocess.run([exe, str(walk_bag), "--output", str(tmp_path / "x.jpg")], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and ".png" in r.stderr
