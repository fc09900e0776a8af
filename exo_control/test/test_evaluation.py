"""The WECC experiment's scoring on synthetic data with known answers, the claims' verdicts, and the --quick
command end to end (tables, claims and a PNG from real batch trials)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from exo_control.evaluation.claims import Results, c6, c7
from exo_control.evaluation.protocol import ExperimentConfig, TrialSpec
from exo_control.evaluation.scoring import (
    cycle_means,
    cycles,
    debounce,
    gait_curves,
    heel_strikes,
    interaction_metric,
    leg_phases,
    score_metric,
    summarize,
)
from exo_control.evaluation.summary import TrialSummary, oscillation_index
from exo_control.evaluation.trial import TrialLog

DT = 0.003


def _contacts(n: int, period: int, stance: int, offset: int) -> np.ndarray:
    """A leg in contact for ``stance`` of every ``period`` samples, heel strikes at offset + k * period."""
    k = (np.arange(n) - offset) % period
    return k < stance


def test_debounce_merges_short_runs_and_keeps_long_ones():
    m = np.array([1] * 20 + [0] * 2 + [1] * 20 + [0] * 30 + [1] * 1 + [0] * 30 + [1] * 20, dtype=bool)
    out = debounce(m, 5)
    expect = np.array([1] * 42 + [0] * 61 + [1] * 20, dtype=bool)
    assert np.array_equal(out, expect)
    assert np.array_equal(debounce(m, 1), m)
    # a short run at either end is kept: the log cuts it
    edge = np.array([0, 0] + [1] * 30, dtype=bool)
    assert np.array_equal(debounce(edge, 5), edge)


def test_heel_strikes_and_whole_cycles_within_the_window():
    c = _contacts(1000, 300, 210, 50)
    hs = heel_strikes(c)
    assert hs.tolist() == [50, 350, 650, 950]
    assert cycles(hs, 0, 1000) == [(50, 350), (350, 650), (650, 950)]
    assert cycles(hs, 100, 1000) == [(350, 650), (650, 950)]        # the dropped start cuts the first cycle


def test_phase_means_normalization_and_sd_known_answers():
    body = 71.6
    n, period, stance = 3000, 1000, 700
    t = np.arange(n) * DT
    contact = np.stack([_contacts(n, period, stance, 100), _contacts(n, period, stance, 600)], axis=1)
    ph = leg_phases(contact, t, drop=0.0, min_duration=0.05)
    assert ph.cycles["left"] == [(100, 1100), (1100, 2100)]
    assert ph.cycles["right"] == [(600, 1600), (1600, 2600)]
    tau = np.zeros((n, 5))
    # hips: 0.10 Nm/kg in stance, 0.05 in swing, sign flipping (the metric takes |.|); knees: cycle k -> 0.1 (k+1)
    for col, leg in ((1, 0), (3, 1)):
        tau[:, col] = np.where(contact[:, leg], 0.10, -0.05) * body
    for col, leg in ((2, 0), (4, 1)):
        for k, (a, b) in enumerate(ph.cycles["left" if leg == 0 else "right"]):
            tau[a:b, col] = -0.1 * (k + 1) * body
    sc = score_metric(interaction_metric(tau, None, "transparency"), ph, body)
    assert np.allclose(sc["hip"]["stance"], 0.10) and np.allclose(sc["hip"]["swing"], 0.05)
    assert np.allclose(sc["hip"]["whole"], 0.7 * 0.10 + 0.3 * 0.05)
    assert sc["hip"]["stance"].size == 4                                  # 2 cycles x 2 legs pooled
    knee = summarize(sc["knee"]["stance"])
    assert knee.n == 4
    assert knee.mean == pytest.approx(0.15)                               # cycles 0.1, 0.2 on both legs
    assert knee.sd == pytest.approx(np.std([0.1, 0.2, 0.1, 0.2], ddof=1))
    # rendering: |tau - tau*|
    desired = tau.copy()
    desired[:, 1] -= 0.02 * body
    sr = score_metric(interaction_metric(tau, desired, "rendering"), ph, body)
    assert np.allclose(sr["hip"]["stance"][:2], 0.02)                     # left hip cycles come first
    assert np.allclose(sr["hip"]["stance"][2:], 0.0)                      # right hip: no error


def test_cycle_means_skip_invalid_samples_and_drop_window():
    v = np.array([1.0, np.nan, 3.0, 10.0, 10.0, 2.0])
    st = np.array([True, True, True, False, False, True])
    out = cycle_means(v, st, [(0, 5)])
    assert out["stance"][0] == pytest.approx(2.0) and out["swing"][0] == pytest.approx(10.0)
    assert out["whole"][0] == pytest.approx(6.0)
    t = np.arange(2000) * DT
    c = np.stack([_contacts(2000, 500, 350, 0), _contacts(2000, 500, 350, 250)], axis=1)
    ph = leg_phases(c, t, drop=1.0, min_duration=0.05)                    # drop 1 s = 333 samples
    assert all(a >= 333 for a, _ in ph.cycles["left"] + ph.cycles["right"])


def test_gait_curves_resample_each_cycle_to_percent():
    n = 2000
    t = np.arange(n) * DT
    c = np.stack([_contacts(n, 500, 350, 0), _contacts(n, 500, 350, 250)], axis=1)
    ph = leg_phases(c, t, 0.0, 0.05)
    sig = np.zeros((n, 5))
    for leg, col in (("left", 1), ("right", 3)):
        for a, b in ph.cycles[leg]:
            sig[a:b + 1, col] = np.sin(2 * np.pi * np.linspace(0.0, 1.0, b - a + 1))  # 0 and 100 % = heel strike
    cur = gait_curves(sig, ph, "hip")
    assert cur.shape == (len(ph.cycles["left"]) + len(ph.cycles["right"]), 101)
    assert np.allclose(cur, np.sin(2 * np.pi * np.linspace(0, 1, 101)), atol=1e-3)


def test_oscillation_index_sees_a_quarter_rate_oscillation():
    t = np.arange(3000) * DT
    gait = 20 * np.sin(2 * np.pi * t / 3.0)[:, None] * np.ones((1, 4))
    hf, _ = oscillation_index(gait, DT, 40.0)
    assert hf < 0.01
    chatter = gait + 40 * np.sin(2 * np.pi * 83.3 * t)[:, None]
    hf, peak = oscillation_index(chatter, DT, 40.0)
    assert hf > 0.5 and abs(peak - 83.3) < 1.0


def _summary(ctrl, st_hip, sw_hip, st_knee, sw_knee, seed=0, mode="transparency") -> TrialSummary:
    s = TrialSummary(f"nominal__{ctrl}__{mode}__s{seed}", "nominal", ctrl, mode, seed, "batch", {})
    block = {"hip": {"stance": np.array([st_hip]), "swing": np.array([sw_hip]), "whole": np.array([st_hip])},
             "knee": {"stance": np.array([st_knee]), "swing": np.array([sw_knee]), "whole": np.array([st_knee])}}
    s.scores = {"truth": block, "paper": block}
    return s


def test_claims_pass_and_fail_on_the_stated_orderings():
    cfg = ExperimentConfig()
    good = Results([_summary("wecc", 0.08, 0.07, 0.07, 0.07), _summary("simplified", 0.16, 0.06, 0.14, 0.07),
                    _summary("no_drive", 0.13, 0.11, 0.25, 0.05)])
    assert c6(good, cfg, "nominal").passed is True
    assert c7(good, cfg, "nominal").passed is True
    bad = Results([_summary("wecc", 0.17, 0.07, 0.07, 0.07), _summary("simplified", 0.16, 0.10, 0.14, 0.07),
                   _summary("no_drive", 0.13, 0.11, 0.10, 0.05)])
    assert c6(bad, cfg, "nominal").passed is False                   # stance hip order and swing gap both wrong
    assert c7(bad, cfg, "nominal").passed is False                   # the no-drive stance knee is not the worst
    assert c6(Results([]), cfg, "nominal").passed is None            # not run is never a pass


def test_trial_log_roundtrip_and_spec_digest(tmp_path):
    spec = TrialSpec("nominal", "wecc", "transparency", 1, 10.0, 2.0)
    log = TrialLog({"t": np.arange(5) * DT, "true_tau_int": np.ones((5, 5))},
                   {"spec": spec.to_dict(), "digest": spec.digest()})
    log.save(tmp_path, spec.trial_id)
    back = TrialLog.load(tmp_path, spec.trial_id)
    assert np.array_equal(back["true_tau_int"], log["true_tau_int"]) and back.meta["digest"] == spec.digest()
    assert TrialSpec("nominal", "wecc", "transparency", 1, 20.0, 2.0).digest() != spec.digest()
    with pytest.raises(ValueError, match="workers"):
        ExperimentConfig(workers=3).validate()
    with pytest.raises(ValueError, match="condition"):
        ExperimentConfig(conditions=[["pid", "transparency"]]).validate()


def test_quick_command_end_to_end_writes_tables_claims_and_png(tmp_path, capsys):
    """Two real batch trials (6.6 s, one whole cycle per leg) through the command, then a resumed second call."""
    from exo_control.evaluation.cli import main
    from exo_control.evaluation.protocol import default_params_file

    doc = yaml.safe_load(default_params_file().read_text())
    p = doc["wecc_experiment"]["ros__parameters"]
    p["conditions"] = [["wecc", "transparency"], ["simplified", "rendering"]]
    p["quick"].update({"mvirt_scales": [1.0], "overground_seeds": 0, "nofilter_modes": []})
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    assert main(["--quick", "--params", str(params), "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "Table VI form" in report and "Table VIII form" in report and "| C6 |" in report
    rows = (out / "tables.csv").read_text().splitlines()
    assert rows[0].startswith("setting,source,table,mode,joint,phase,controller,mean,sd,n_cycles")
    wecc_hip = [r.split(",") for r in rows[1:] if ",truth,VI,transparency,hip,stance,wecc," in r]
    assert wecc_hip and 0.0 < float(wecc_hip[0][7]) < 2.0 and int(wecc_hip[0][9]) >= 2
    png = out / "img" / "wecc_cycle_nominal_truth.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {p.stem for p in (out / "trials").glob("*.json")} == {
        "nominal__wecc__transparency__s0", "nominal__simplified__rendering__s0"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 2 and summary["claims"]["nominal"]["C15"] == "not run"
    capsys.readouterr()
    assert main(["--quick", "--params", str(params), "--out", str(out)]) == 0      # resume: nothing rerun
    assert "2 of 2 trials already" in capsys.readouterr().err
