"""Design files and the synthesis / 1-DOF commands (exit codes, outputs)."""

from pathlib import Path

import pytest
import yaml
from exo_control.core.admittance_controller import sampled_closed_loop
from exo_control.core.admittance_design import evaluate
from exo_control.core.admittance_io import DesignFileError, load_gains, load_model
from exo_control.tools import admittance_synthesize

ROOT = Path(__file__).resolve().parents[2]


def test_shipped_model_and_gains_files_are_consistent():
    params, settings = load_model(ROOT / "config/params/admittance_model_paper.yaml")
    assert settings.epsilon == 0.4 and settings.passivity
    for name, target in (("A000", 0.0), ("A002", 0.02), ("A005", 0.05), ("A014", 0.14)):
        path = ROOT / f"config/admittance_gains_paper_{name}.yaml"
        rep = evaluate(params, load_gains(path), settings)
        assert rep.feasible and abs(rep.A - target) <= 1e-3 and rep.R <= 1e-3, name
    sim_params, sim_settings = load_model(ROOT / "config/params/admittance_model_sim_hip.yaml")
    g = load_gains(ROOT / "config/admittance_gains_sim_hip.yaml")
    rep = evaluate(sim_params, g, sim_settings)
    assert rep.feasible and rep.A == pytest.approx(0.05, abs=1e-3)
    for rate in (333.33, 1000.0):
        assert sampled_closed_loop(sim_params, g, rate, 1).is_stable()


def test_bad_files(tmp_path):
    with pytest.raises(DesignFileError, match="no such file"):
        load_model(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("model: {I_h: -1}\n")
    with pytest.raises(DesignFileError, match="positive"):
        load_model(bad)
    bad.write_text("model: {}\ndesign: {epsilonn: 1}\n")
    with pytest.raises(DesignFileError, match="unknown design"):
        load_model(bad)
    bad.write_text("admittance_gains: {K_theta: 1, K_omega: 1, K_alpha: 0, omega_l0: 10}\nfeasible: false\n")
    with pytest.raises(DesignFileError, match="infeasible"):
        load_gains(bad)


def test_synthesize_command_writes_yaml_and_png(tmp_path):
    out, png = tmp_path / "g.yaml", tmp_path / "g.png"
    assert admittance_synthesize.main(["--target", "0.0", "--output", str(out), "--plot", str(png), "--quiet"]) == 0
    doc = yaml.safe_load(out.read_text())
    assert set(doc["admittance_gains"]) == {"K_theta", "K_omega", "K_alpha", "omega_l0"}
    assert doc["feasible"] and doc["margins"]["passive"] and doc["margins"]["gain_margin"] > 1
    assert png.stat().st_size > 10000


def test_synthesize_command_infeasible_and_bad_input(tmp_path, capsys):
    out = tmp_path / "g.yaml"
    heavy = tmp_path / "heavy.yaml"
    heavy.write_text("model: {I_e: 1.9, b_e: 1.0, k_e: 0.0}\ndesign: {maxfev: 1500, restarts: false}\n")
    assert admittance_synthesize.main(["--target", "0.02", "--model", str(heavy), "--output", str(out),
                                       "--quiet"]) == 1
    assert "INFEASIBLE" in capsys.readouterr().err and not out.exists()
    assert admittance_synthesize.main(["--target", "2", "--output", str(out)]) == 2
    assert admittance_synthesize.main(["--target", "0.1", "--model", str(tmp_path / "nope.yaml"),
                                       "--output", str(out)]) == 2
