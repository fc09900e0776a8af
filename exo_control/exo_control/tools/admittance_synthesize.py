"""admittance_synthesize: gains of the admittance-shaping hip controller for a target assistance ratio.

    ros2 run exo_control admittance_synthesize --target 0.05 \\
        --model config/params/admittance_model_paper.yaml --output config/admittance_gains_paper_A005.yaml

Solves (28) by Nelder-Mead under coupled stability (16), coupled passivity (17) and comfort (22), stepping the
target from 0 (spec/admittance_shaping.md §3), prints every step, writes {K_theta, K_omega, K_alpha, omega_l0} with
every margin to the YAML file, and plots |X_h|, |X_heu| and their phases to a PNG. Exit codes: 0 written;
1 target infeasible (the message gives the best feasible assistance ratio; nothing is written unless
--write-best); 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from exo_control.core.admittance_design import DesignSettings, SynthesisResult, synthesize
from exo_control.core.admittance_io import DesignFileError, load_model, settings_from_dict, write_gains
from exo_control.core.admittance_model import AdmittanceGains, CoupledModel, LegExoParams


def plot_design(path: Path, params: LegExoParams, gains: AdmittanceGains, title: str, omega_f: float) -> Path:
    """|X_h|, |X_heu| (and the unpowered exo) and the phases against frequency, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.logspace(-1, 2.5, 1500)
    m = CoupledModel(params, gains)
    m0 = CoupledModel(params, AdmittanceGains.zero(gains.omega_l0))
    Xh, Xheu, X0 = m.X_h(w), m.X_heu(w), m0.X_heu(w)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    ax1.loglog(w, np.abs(Xh), "k-", label="|X_h| leg alone (7)")
    ax1.loglog(w, np.abs(X0), "C7--", label="|X_heu| unpowered exo")
    ax1.loglog(w, np.abs(Xheu), "C3-", label="|X_heu| with controller (13)")
    ax1.axvline(omega_f, color="C0", lw=0.8, ls=":", label=f"omega_f = {omega_f:g} rad/s")
    ax1.set_ylabel("integral admittance [rad/(N m)]")
    ax1.legend(loc="lower left", fontsize=8)
    ax1.grid(True, which="both", alpha=0.3)
    ax1.set_title(title, fontsize=9)
    ax2.semilogx(w, np.degrees(np.angle(Xh)), "k-", label="angle X_h")
    ax2.semilogx(w, np.degrees(np.unwrap(np.angle(Xheu))), "C3-", label="angle X_heu")
    ax2.axhspan(-180, 0, color="C2", alpha=0.08, label="passive band (17)")
    ax2.axvline(omega_f, color="C0", lw=0.8, ls=":")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [rad/s]")
    ax2.set_ylim(-200, 20)
    ax2.legend(loc="lower left", fontsize=8)
    ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _epsilon(text: str) -> float | None:
    return None if text.lower() in ("none", "off", "inf") else float(text)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="admittance_synthesize", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", type=float, required=True, help="desired assistance ratio A_d in [0, 1]")
    ap.add_argument("--model", type=Path, default=None,
                    help="model YAML (model: I_h b_h k_h I_e b_e k_e b_c k_c; optional design:); default: paper")
    ap.add_argument("--output", type=Path, required=True,
                    help="gains YAML to write (e.g. config/admittance_gains_X.yaml)")
    ap.add_argument("--plot", type=Path, default=None,
                    help="PNG of |X_h|, |X_heu| and phase (default results/admittance/<output stem>.png)")
    ap.add_argument("--epsilon", type=str, default=None, help="comfort bound (22), or 'none'")
    ap.add_argument("--no-passivity", action="store_true", help="drop the passivity constraint (17)")
    ap.add_argument("--w-R", type=float, default=None, help="weight of the resistance ratio in (28)")
    ap.add_argument("--step", type=float, default=None, help="continuation step of the target (default 0.01)")
    ap.add_argument("--write-best", action="store_true",
                    help="when the target is infeasible, write the best feasible design anyway (exit code still 1)")
    ap.add_argument("--quiet", action="store_true", help="no per-step progress")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.model is not None:
            params, settings = load_model(args.model)
        else:
            params, settings = LegExoParams.paper(), DesignSettings()
        over: dict = {}
        if args.epsilon is not None:
            over["epsilon"] = _epsilon(args.epsilon)
        if args.no_passivity:
            over["passivity"] = False
        if args.w_R is not None:
            over["w_R"] = args.w_R
        if args.step is not None:
            over["step"] = args.step
        settings = settings_from_dict(over, settings)
        if not 0.0 <= args.target <= 1.0:
            raise DesignFileError(f"--target {args.target}: must be in [0, 1]")
    except (DesignFileError, ValueError) as exc:
        print(f"admittance_synthesize: error: {exc}", file=sys.stderr)
        return 2
    print(f"synthesizing A_d = {args.target:g} for {params.as_dict()}\n  settings: passivity "
          f"{'on' if settings.passivity else 'off'}, epsilon {settings.epsilon}, w_R {settings.w_R}, "
          f"omega_f {settings.omega_f} rad/s, step {settings.step}", flush=True)
    try:
        res: SynthesisResult = synthesize(args.target, params, settings,
                                          None if args.quiet else (lambda s: print("  " + s, flush=True)))
    except ValueError as exc:
        print(f"admittance_synthesize: error: {exc}", file=sys.stderr)
        return 2
    rep = res.report
    if not res.feasible:
        print(f"INFEASIBLE: {res.message}", file=sys.stderr)
        if not args.write_best:
            return 1
    g = rep.gains
    print(f"gains: K_theta = {g.K_theta:.4f} N m/rad, K_omega = {g.K_omega:.4f} N m s/rad, "
          f"K_alpha = {g.K_alpha:.5f} kg m^2, omega_l0 = {g.omega_l0:.2f} rad/s")
    print(f"margins: A = {rep.A:.4f}, R = {rep.R:.2e}, GM = {rep.gain_margin:.3f}, max Re pole = "
          f"{rep.max_pole_real:.3f} 1/s, passivity margin = {rep.passivity_margin:.2e} "
          f"({'passive' if rep.passive else 'NOT passive'}), zeta_heu = {rep.zeta_heu:.4f} "
          f"(change {rep.zeta_change:.3f}), |X_heu/X_h| at 4 rad/s = {rep.ratio_at_4:.3f}, free-exo pole = "
          f"{rep.free_exo_rhp:+.1f} 1/s (unstable unstrapped), max |tau_e/tau_h| = {rep.torque_per_human_torque:.3f}")
    if g.K_alpha > 1.0:
        print("warning: K_alpha > 1 kg m^2 (spec §9 item 10)", file=sys.stderr)
    note = "" if res.feasible else f"NOT the requested target: {res.message}"
    out = write_gains(args.output, res, params, settings, note)
    png = args.plot or Path("results") / "admittance" / (args.output.stem + ".png")
    title = (f"A_d = {args.target:g}: A = {rep.A:.4f}, R = {rep.R:.1e}, GM = {rep.gain_margin:.2f}, "
             f"zeta {rep.zeta_h:.3f} -> {rep.zeta_heu:.3f}\nK_theta {g.K_theta:.3f}, K_omega {g.K_omega:.3f}, "
             f"K_alpha {g.K_alpha:.4f}, omega_l0 {g.omega_l0:.1f}")
    plot_design(png, params, g, title, settings.omega_f)
    print(f"wrote {out} and {png}")
    return 0 if res.feasible else 1


if __name__ == "__main__":
    raise SystemExit(main())
