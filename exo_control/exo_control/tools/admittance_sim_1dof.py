"""admittance_sim_1dof: the 1-DOF coupled leg-exo simulation of the admittance-shaping claims.

    ros2 run exo_control admittance_sim_1dof [--gains config/admittance_gains_paper_A005.yaml ...] [--rate 333]

Runs the time-domain model of spec/admittance_shaping.md §7 (exact ZOH plant, the runtime controller class, one
sample of computation delay, finite-difference velocity by default) and prints, beside the spec's §8 figures:
- motion amplification: τ_h = 2 sin(4 t) N m → θ_h amplitude for the bare leg, the unpowered exo and each design,
  with the exo torque amplitude and its phase against θ̇_e (negative-damper signature);
- torque reduction: θ_h = 0.2 sin(4 t) rad prescribed → the human torque needed, relative to the bare leg;
- the decoupled (unstrapped) arm: diverges, and the runtime's velocity watchdog trips.
Plots the time traces to a PNG.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from exo_control.core.admittance_io import DesignFileError, load_gains, load_model
from exo_control.core.admittance_model import AdmittanceGains, CoupledModel, LegExoParams
from exo_control.core.admittance_sim import OneDofSim, decoupled_run, summarize

#: spec §3.5 / §8 item 7 reference designs, used when no --gains is given (the tests check properties, not gains)
REFERENCE = {
    "A_d=0.02 (spec §3.5)": AdmittanceGains(0.354, 0.783, 0.0113, 24.4),
    "A_d=0.05 (spec §3.5)": AdmittanceGains(0.350, 1.377, 0.0115, 19.0),
    "A_d=0.14 (spec §3.5)": AdmittanceGains(7.027, 1.732, 0.1538, 18.5),
}
#: spec §8 items 1, 2, 7, 8: θ_h amplitude [rad] under 2 sin 4t, and the torque ratio for the same motion
SPEC_AMPLITUDE = {"bare leg": 0.1427, "unpowered exo": 0.130, "A_d=0.02 (spec §3.5)": 0.164,
                  "A_d=0.05 (spec §3.5)": 0.203, "A_d=0.14 (spec §3.5)": 0.232}
SPEC_TORQUE_RATIO = {"bare leg": 1.0, "unpowered exo": 1.0 / 0.91, "A_d=0.02 (spec §3.5)": 0.87,
                     "A_d=0.05 (spec §3.5)": 0.70, "A_d=0.14 (spec §3.5)": 1.0 / 1.63}
SPEC_TAU_E = {"A_d=0.02 (spec §3.5)": 0.52, "A_d=0.05 (spec §3.5)": 1.13, "A_d=0.14 (spec §3.5)": 2.1}
SPEC_PHASE = {"A_d=0.02 (spec §3.5)": -3.0, "A_d=0.05 (spec §3.5)": -2.0, "A_d=0.14 (spec §3.5)": -31.0}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="admittance_sim_1dof", description=__doc__.split("\n\n")[0])
    ap.add_argument("--gains", type=Path, nargs="*", default=None, help="gains YAML files (default: spec §3.5 rows)")
    ap.add_argument("--model", type=Path, default=None, help="model YAML (default: the paper's leg and exo)")
    ap.add_argument("--rate", type=float, default=1000.0, help="controller rate [Hz] (333 or 1000)")
    ap.add_argument("--delay", type=int, default=1, help="computation delay [samples]")
    ap.add_argument("--velocity", choices=("measured", "difference"), default="difference")
    ap.add_argument("--duration", type=float, default=40.0, help="[s] per run (steady state = last 4 periods)")
    ap.add_argument("--plot", type=Path, default=Path("results/admittance/sim_1dof.png"))
    args = ap.parse_args(argv)
    try:
        params = load_model(args.model)[0] if args.model else LegExoParams.paper()
        designs = ({p.stem: load_gains(p) for p in args.gains} if args.gains else dict(REFERENCE))
    except DesignFileError as exc:
        print(f"admittance_sim_1dof: error: {exc}", file=sys.stderr)
        return 2
    omega = 4.0
    amp_tau, amp_th = 2.0, 0.2
    cases: list[tuple[str, OneDofSim]] = [("bare leg", OneDofSim(params, args.rate, exo=False)),
                                          ("unpowered exo", OneDofSim(params, args.rate, None, True, args.delay))]
    cases += [(name, OneDofSim(params, args.rate, g, True, args.delay, args.velocity)) for name, g in designs.items()]
    print(f"1-DOF coupled model at {args.rate:g} Hz, {args.delay}-sample delay, {args.velocity} velocity; "
          f"steady state of {args.duration:g} s runs")
    print(f"\nmotion amplification: tau_h = {amp_tau:g} sin({omega:g} t) N m")
    print(f"{'case':24s} {'theta_h amp':>11s} {'spec':>7s} {'ratio':>6s} {'freq.resp':>9s} {'tau_e amp':>9s} "
          f"{'spec':>5s} {'phase':>6s} {'spec':>5s} {'sat %':>5s}")
    traces = {}
    base_amp = None
    rows_ok = True
    for name, sim in cases:
        print(f"  running {name} ...", end="\r", file=sys.stderr, flush=True)
        tr = sim.run_torque(lambda t: amp_tau * math.sin(omega * t), args.duration)
        traces[name] = tr
        s = summarize(tr, omega)
        if not math.isfinite(s.theta_h_amplitude):
            print(f"{name:24s} diverged")
            rows_ok = False
            continue
        base_amp = base_amp or s.theta_h_amplitude
        if name == "bare leg":
            fr = abs(CoupledModel(params, AdmittanceGains.zero()).X_h(omega)) * amp_tau
        else:
            g = sim.controller.gains if sim.controller else AdmittanceGains.zero()
            fr = abs(CoupledModel(params, g).X_heu(omega)) * amp_tau
        spec = SPEC_AMPLITUDE.get(name)
        print(f"{name:24s} {s.theta_h_amplitude:11.4f} {spec if spec else float('nan'):7.4f} "
              f"{s.theta_h_amplitude / base_amp:6.3f} {fr:9.4f} {s.tau_e_amplitude:9.3f} "
              f"{SPEC_TAU_E.get(name, float('nan')):5.2f} {s.tau_e_phase_vs_omega_e:6.1f} "
              f"{SPEC_PHASE.get(name, float('nan')):5.0f} {100 * s.saturated_fraction:5.1f}")
    print(f"\ntorque reduction: theta_h = {amp_th:g} sin({omega:g} t) rad prescribed, tau_h solved from (1)")
    print(f"{'case':24s} {'tau_h amp':>9s} {'vs bare':>7s} {'spec':>6s} {'tau_e amp':>9s}")
    base_tau = None
    for name, sim in cases:
        tr = sim.run_motion(lambda t: amp_th * math.sin(omega * t), lambda t: amp_th * omega * math.cos(omega * t),
                            lambda t: -amp_th * omega**2 * math.sin(omega * t), args.duration)
        s = summarize(tr, omega)
        base_tau = base_tau or s.tau_h_amplitude
        print(f"{name:24s} {s.tau_h_amplitude:9.3f} {s.tau_h_amplitude / base_tau:7.3f} "
              f"{SPEC_TORQUE_RATIO.get(name, float('nan')):6.3f} {s.tau_e_amplitude:9.3f}")
    print("\ndecoupled arm (not strapped to a leg; spec §8 item 11):")
    for name, g in designs.items():
        t_trip, why = decoupled_run(params, g, args.rate)
        print(f"  {name:24s} trip after {t_trip * 1e3:.0f} ms: {why}")
    _plot(args.plot, traces, omega)
    print(f"\nwrote {args.plot}")
    return 0 if rows_ok else 1


def _plot(path: Path, traces: dict, omega: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name, tr in traces.items():
        m = tr.t >= tr.t[-1] - 3 * 2 * math.pi / omega
        a1.plot(tr.t[m], tr.theta_h[m], label=name)
        if np.any(tr.tau_e[m] != 0):
            a2.plot(tr.t[m], tr.tau_e[m], label=name)
    a1.set_ylabel("theta_h [rad]")
    a1.set_title("1-DOF coupled model, tau_h = 2 sin(4t) N m: motion amplification")
    a1.legend(fontsize=8)
    a2.set_ylabel("tau_e [N m]")
    a2.set_xlabel("t [s]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
