"""The README's main job (`make demo`): it starts the simulated graph, walks, leaves a complete bag and prints a
summary. Run short here; the command is the same one a newcomer pastes."""

import subprocess
import sys
from pathlib import Path

import pytest
from exo_tools.core.bag import bag_summary

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.system
def test_main_job_walks_records_and_summarizes(tmp_path, graph_env):
    out = tmp_path / "bag"
    proc = subprocess.run([sys.executable, str(ROOT / "ros_ws/scripts/demo.py"), "--duration", "4", "--out", str(out)],
                          env=graph_env, capture_output=True, text=True, timeout=240)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-3000:]
    assert (out / "metadata.yaml").is_file()
    topics = {t.topic: t.count for t in bag_summary(out).topics}
    for topic in ("/joint_states", "/imu", "/foot_force/left", "/gait_state", "/interaction_torque",
                  "/joint_torque_cmd", "/sim/ground_truth"):
        assert topics.get(topic, 0) > 0, f"{topic} missing from the bag: {topics}"
    assert "[summary]" in text and "heel strikes" in text and "left_knee" in text


@pytest.mark.system
def test_main_job_refuses_an_existing_bag_path(tmp_path, graph_env):
    proc = subprocess.run([sys.executable, str(ROOT / "ros_ws/scripts/demo.py"), "--out", str(tmp_path)],
                          env=graph_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "exists" in proc.stderr
