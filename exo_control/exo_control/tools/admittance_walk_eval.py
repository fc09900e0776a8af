"""admittance_walk_eval: does the admittance-shaping hip controller assist walking in the simulator? (issue 5)

    admittance_walk_eval batch [--seeds 1 2 3] [--duration 35] [--designs G.yaml ...] [--gating none swing]
    admittance_walk_eval bags --baseline BAG_OFF --assisted BAG_ON [--design G.yaml]
    admittance_walk_eval graph [--duration 25] [--gating swing] [--out results/admittance/walk_graph]

batch: walking trials of the simulator core (exo_sim ExoSim, human_mode cuffs, config/params/sim.yaml) with
(a) no-drive (zero motor torque on all joints) and (b) the admittance law on the hips with the knees at zero torque,
for each synthesized design and each phase gating (none: the law over the whole cycle; swing: only in the leg's
swing, from the gait-state machine on the measured foot forces, as gait_state_node gives it to the node); several
seeds; the first --drop seconds are dropped. Per gait cycle and hip it compares the hip motion (RMS angle, RMS
velocity, range, swing excursion), the RMS true human hip torque and the cuff torque (whole cycle, swing, stance)
and the touch-downs per cycle against no-drive, prints the ratios beside the 1-DOF prediction of each design at the
gait frequency, and plots hip angle and human hip torque against gait-cycle percent (PNG). Trials are cached (npz,
keyed by their inputs) under --out.

bags: the same comparison from two bags of config/launch/admittance_walk.launch.yaml (enabled:=false and :=true).
graph: records those two bags (the launch file with --gating, sim-time lockstep, own ROS_DOMAIN_ID) and then runs
`bags` on them.

Exit codes: 0 done; 1 a trial fell or a bag is unusable; 2 bad arguments or files.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from exo_control.core.admittance_controller import GATING_MODES, RuntimeConfig
from exo_control.tools.admittance_walk import (
    AdmittanceHips,
    Comparison,
    Design,
    WalkEvalError,
    WalkSeries,
    ZeroTorque,
    compare,
    cycle_figures,
    format_comparison,
    load_design,
    one_dof_prediction,
    phase_profile,
    plot_profiles,
    read_walk_bag,
    sim_limits,
)

DEFAULT_DESIGNS = ("admittance_gains_sim_hip.yaml", "admittance_gains_sim_hip_A030.yaml")
BASELINE = "no-drive"


def _config_dir() -> Path:
    from exo_control.core.pipeline import config_dir

    return config_dir()


def _repo_config() -> Path:
    """config/ of the source tree, where the gains files live (exo_config installs only params/launch/urdf/eds):
    $EXO_ROOT/config, ./config, then the tree this module sits in."""
    cands = [Path(os.environ["EXO_ROOT"]) / "config"] if os.environ.get("EXO_ROOT") else []
    cands += [Path.cwd() / "config", Path(__file__).resolve().parents[3] / "config"]
    for c in cands:
        if (c / DEFAULT_DESIGNS[0]).is_file():
            return c
    return cands[0]


def _node_params(name: str) -> dict:
    from exo_control.core.pipeline import load_node_params

    return load_node_params(name)


@dataclass(frozen=True, slots=True)
class TrialSpec:
    """One batch trial: the condition (None = no-drive), seed, duration and the settings that shape it."""

    design: Design | None
    seed: int
    duration: float
    torque_limit: float
    sim_params: tuple            # sorted items of the sim's params (plus human_mode: cuffs)
    runtime: RuntimeConfig
    gait: tuple = ()             # sorted items of the gait-state machine's params (gating swing)

    @property
    def label(self) -> str:
        return BASELINE if self.design is None else condition_label(self.design, self.runtime.gating)

    def key(self) -> str:
        h = hashlib.sha1(repr((self.design.digest() if self.design else None, self.seed, self.duration,
                               self.torque_limit, self.sim_params, self.runtime, self.gait)).encode()).hexdigest()[:12]
        return f"{self.label.replace('=', '')}_s{self.seed}_{h}"


def condition_label(design: Design, gating: str) -> str:
    """'A_d=0.05' (ungated) or 'A_d=0.05 swing' (gated)."""
    return design.label if gating == "none" else f"{design.label} {gating}"


def runtime_config(rate: float, torque_limit: float, gating: str = "none",
                   gate_ramp_time: float | None = None) -> RuntimeConfig:
    """The node's runtime settings from config/params/admittance.yaml, with the launch file's rate, limit and gating
    (``gate_ramp_time`` None: the YAML's)."""
    p = _node_params("admittance")
    off = p.get("theta_offset", [0.0, 0.0])
    ramp = float(p.get("gate_ramp_time", 0.1)) if gate_ramp_time is None else float(gate_ramp_time)
    return RuntimeConfig(rate=float(rate), torque_limit=float(torque_limit), ramp_time=float(p.get("ramp_time", 1.0)),
                         stale_samples=float(p.get("stale_samples", 2.0)),
                         velocity_limit=float(p.get("velocity_limit", 8.0)),
                         velocity_source=str(p.get("velocity_source", "measured")),
                         prewarp=bool(p.get("prewarp", True)), theta_offset=(float(off[0]), float(off[1])),
                         gating=gating, gate_ramp_time=ramp,
                         gait_stale_time=float(p.get("gait_stale_time", 0.05)))


def gait_params_items() -> tuple:
    """gait_state_node's GaitParams fields from config/params/gait_state.yaml (sorted items)."""
    from exo_estimation.core.gait import GaitParams

    p = _node_params("gait_state")
    return tuple(sorted((k, v) for k, v in p.items() if k in GaitParams.__dataclass_fields__))


def run_spec(spec: TrialSpec) -> WalkSeries:
    """Run one batch trial (in a worker process)."""
    from exo_sim.core.batch import run_trial
    from exo_sim.core.plant import ExoSim, SimConfig

    params = dict(spec.sim_params)
    cfg = SimConfig.from_yaml(params, seed=int(spec.seed))
    limits = sim_limits(params)
    if spec.design is None:
        ctl = ZeroTorque(limits)
    else:
        from exo_estimation.core.gait import GaitParams

        ctl = AdmittanceHips(spec.design.gains, spec.runtime, limits, spec.label, GaitParams(**dict(spec.gait)))
    sim = ExoSim(cfg)
    log = run_trial(sim, ctl, spec.duration, progress=False)
    return WalkSeries.from_trial_log(log, spec.label)


def _run_cached(spec: TrialSpec, out: Path) -> tuple[TrialSpec, WalkSeries, float, bool]:
    path = out / "trials" / f"{spec.key()}.npz"
    if path.is_file():
        try:
            return spec, WalkSeries.load(path), 0.0, True
        except (OSError, ValueError, KeyError):
            path.unlink(missing_ok=True)
    t0 = time.monotonic()
    s = run_spec(spec)
    s.save(path)
    return spec, s, time.monotonic() - t0, False


def _print(msg: str) -> None:
    print(msg, flush=True)


def evaluate(groups: dict[str, list[WalkSeries]], designs: dict[str, Design], drop: float, gait_cycle: float,
             plot: Path | None, title: str, swing_from: float | None = None) -> tuple[str, list[Comparison]]:
    """Figures of every condition against the baseline group; returns the text and the comparisons."""
    base = [cycle_figures(s, drop) for s in groups[BASELINE]]
    prof_base = phase_profile(groups[BASELINE], drop, label=BASELINE)
    comps: list[Comparison] = []
    preds = {}
    profiles = [prof_base]
    w_gait = 2.0 * math.pi / gait_cycle
    for label, series in groups.items():
        if label == BASELINE:
            continue
        comps.append(compare(base, [cycle_figures(s, drop) for s in series], label))
        profiles.append(phase_profile(series, drop, label=label))
        if label in designs:
            preds[label] = one_dof_prediction(designs[label], w_gait, prof_base)
    text = format_comparison(comps, preds, title)
    if plot is not None:
        plot_profiles(plot, profiles, title, swing_from)
        text += f"\nplot: {plot}"
    return text, comps


def _gait_cycle(sim_params: dict) -> float:
    return float(sim_params.get("gait_cycle", 3.0))


def _swing_from(sim_params: dict) -> float:
    """[%] of the own gait cycle where the planned swing starts (the reference's stance share)."""
    return 100.0 * float(sim_params.get("stance_fraction", 0.7))


def cmd_batch(args: argparse.Namespace) -> int:
    cfg_dir = _config_dir()
    sim_params = _node_params("sim")
    if not sim_params:
        print(f"admittance_walk_eval: no sim parameters in {cfg_dir}/params/sim.yaml", file=sys.stderr)
        return 2
    sim_params.update({"human_mode": "cuffs", "control_rate": float(args.rate)})
    designs: dict[str, Design] = {}       # condition label -> design
    conditions: list[tuple[Design | None, RuntimeConfig]] = []
    try:
        gait = gait_params_items()
        rt0 = runtime_config(args.rate, args.torque_limit)
        conditions.append((None, rt0))
        for d in args.designs or [str(_repo_config() / n) for n in DEFAULT_DESIGNS]:
            des = load_design(d)
            for gating in args.gating:
                designs[condition_label(des, gating)] = des
                conditions.append((des, runtime_config(args.rate, args.torque_limit, gating, args.gate_ramp_time)))
    except (WalkEvalError, ValueError) as exc:
        print(f"admittance_walk_eval: error: {exc}", file=sys.stderr)
        return 2
    frozen = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in sim_params.items()
                          if not isinstance(v, dict)))
    specs = [TrialSpec(d, s, args.duration, args.torque_limit, frozen, rt, gait if rt.gating != "none" else ())
             for s in args.seeds for d, rt in conditions]
    out = Path(args.out)
    _print(f"admittance_walk_eval batch: {len(specs)} trials ({len(args.seeds)} seeds x {BASELINE} + "
           f"{', '.join(designs)}), {args.duration:g} s each (first {args.drop:g} s dropped), cuffs human, knees at "
           f"zero torque, hip torque limit {args.torque_limit:g} N m, gate ramp {conditions[-1][1].gate_ramp_time:g} s "
           f"(gating swing), {args.workers} worker(s); cache {out}/trials")
    groups: dict[str, list[WalkSeries]] = {BASELINE: [], **{k: [] for k in designs}}
    fell: list[str] = []
    t0 = time.monotonic()
    done = 0
    results: dict[str, WalkSeries] = {}
    if args.workers > 1:
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            futures = [ex.submit(_run_cached, sp, out) for sp in specs]
            for f in futures:
                sp, s, wall, cached = f.result()
                done += 1
                results[sp.key()] = s
                _print(f"  [{done}/{len(specs)}] {sp.label} seed {sp.seed}: "
                       f"{'cached' if cached else f'{wall:.0f} s wall'}{', FELL' if s.fallen else ''} "
                       f"({time.monotonic() - t0:.0f} s elapsed)")
    else:
        for sp in specs:
            sp, s, wall, cached = _run_cached(sp, out)
            done += 1
            results[sp.key()] = s
            _print(f"  [{done}/{len(specs)}] {sp.label} seed {sp.seed}: "
                   f"{'cached' if cached else f'{wall:.0f} s wall'}{', FELL' if s.fallen else ''} "
                   f"({time.monotonic() - t0:.0f} s elapsed)")
    for sp in specs:
        s = results[sp.key()]
        groups[sp.label].append(s if args.until is None else s.until(args.until))
        if s.fallen:
            fell.append(f"{sp.label} seed {sp.seed}")
    for label, d in {d.label: d for d in designs.values()}.items():
        g = d.gains
        _print(f"design {label} ({d.path.name}): K_theta {g.K_theta:.3f}, K_omega {g.K_omega:.3f}, "
               f"K_alpha {g.K_alpha:.4f}, omega_l0 {g.omega_l0:.2f}; A = {d.assistance_ratio:.4f}, "
               f"|X_heu/X_h| at 4 rad/s = {d.margins.get('ratio_at_4rad_s', math.nan):.4f}")
    try:
        text, _ = evaluate(groups, designs, args.drop, _gait_cycle(sim_params), Path(args.plot) if args.plot else None,
                           f"batch: cuffs human, seeds {' '.join(map(str, args.seeds))}, {args.duration:g} s, "
                           f"first {args.drop:g} s dropped"
                           + (f", scored up to {args.until:g} s" if args.until is not None else ""),
                           _swing_from(sim_params))
    except WalkEvalError as exc:
        print(f"admittance_walk_eval: error: {exc}", file=sys.stderr)
        return 1
    _print(text)
    if fell:
        _print(f"FELL: {', '.join(fell)} (their cycles before the fall are still counted)")
        return 1
    return 0


def cmd_bags(args: argparse.Namespace) -> int:
    try:
        off = read_walk_bag(args.baseline, BASELINE)
        on = read_walk_bag(args.assisted)
        design = load_design(args.design or _repo_config() / DEFAULT_DESIGNS[0])
    except WalkEvalError as exc:
        print(f"admittance_walk_eval: error: {exc}", file=sys.stderr)
        return 2 if "design" in str(exc) else 1
    label = args.label or condition_label(design, getattr(args, "gating", "swing"))
    bag_on = on
    series_on = dataclasses.replace(on.series, label=label)
    for name, b in ((BASELINE, off), (label, bag_on)):
        s = b.series
        knee = s.knee_torque_outside_damping(float(np.min(sim_limits(_node_params("sim")).velocity)))
        _print(f"bag {name}: {s.t.size} ground-truth samples over {s.t[-1] - s.t[0]:.1f} s, {b.commands} "
               f"joint_torque_cmd {list(b.command_names)} from {list(b.command_sources)}; knee motor torque beyond the "
               f"last hop's velocity damping {knee:.3g} N m; admittance states {list(b.admittance_states)}; "
               f"diagnostics at ERROR {list(b.diagnostics_errors) or 'none'}; fallen {s.fallen}")
    try:
        sim_params = _node_params("sim")
        text, _ = evaluate({BASELINE: [off.series], label: [series_on]}, {label: design}, args.drop,
                           _gait_cycle(sim_params), Path(args.plot) if args.plot else None,
                           f"graph bags: {Path(args.baseline).name} vs {Path(args.assisted).name}, first "
                           f"{args.drop:g} s dropped", _swing_from(sim_params))
    except WalkEvalError as exc:
        print(f"admittance_walk_eval: error: {exc}", file=sys.stderr)
        return 1
    _print(text)
    return 1 if (off.series.fallen or series_on.fallen) else 0


def record_graph_bag(bag: Path, enabled: bool, duration: float, seed: int, timeout: float,
                     log=_print, gating: str = "swing") -> int:
    """Run config/launch/admittance_walk.launch.yaml once (own ROS_DOMAIN_ID, processes stopped at the end)."""
    from exo_tools.core.procs import ProcessGroup, installed_executable, ros_env, unique_domain_id

    exe = installed_executable("exo_tools", "launch")
    dom = unique_domain_id()
    cmd = [str(exe), "exo_config", "admittance_walk.launch.yaml", f"bag:={bag}", f"enabled:={str(enabled).lower()}",
           f"duration:={duration:g}", f"seed:={seed}", f"gating:={gating}"]
    log(f"  recording {bag} (enabled {enabled}, gating {gating}, {duration:g} s simulated, ROS_DOMAIN_ID {dom})")
    group = ProcessGroup(out=None)
    try:
        proc = group.start("launch", cmd, env=ros_env(dom))
        deadline = time.monotonic() + timeout
        last = time.monotonic()
        seen = 0
        while proc.alive() and time.monotonic() < deadline:
            time.sleep(0.5)
            lines = proc.lines
            for line in lines[seen:]:
                if "sim_node" in line and (" sim " in line or "duration" in line or "error" in line.lower()):
                    log("    " + line.strip())
                    last = time.monotonic()
            seen = len(lines)
            if time.monotonic() - last > 30.0:
                log(f"    ... {time.monotonic() - deadline + timeout:.0f} s wall")
                last = time.monotonic()
        if proc.alive():
            log(f"  timeout after {timeout:g} s wall: stopping the graph")
            return 1
        return int(proc.poll() or 0)
    finally:
        group.stop_all()


def cmd_graph(args: argparse.Namespace) -> int:
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d_%H%M%S")
    bags = {False: out / f"bag_off_{stamp}", True: out / f"bag_on_{stamp}"}
    try:
        for enabled in (False, True):
            rc = record_graph_bag(bags[enabled], enabled, args.duration, args.seed, args.timeout,
                                  gating=args.gating)
            if rc != 0 and not (bags[enabled] / "metadata.yaml").is_file():
                print(f"admittance_walk_eval: the graph run (enabled {enabled}) failed with exit code {rc}",
                      file=sys.stderr)
                return 1
    except FileNotFoundError as exc:
        print(f"admittance_walk_eval: {exc}: build the workspace (bash ros_ws/setup.sh)", file=sys.stderr)
        return 2
    ns = argparse.Namespace(baseline=bags[False], assisted=bags[True], design=args.design, gating=args.gating,
                            label=None, drop=args.drop, plot=args.plot)
    return cmd_bags(ns)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="admittance_walk_eval", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("batch", help="batch walking trials in the simulator core")
    b.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    b.add_argument("--duration", type=float, default=35.0, help="simulated seconds per trial")
    b.add_argument("--drop", type=float, default=5.0, help="seconds dropped at the start")
    b.add_argument("--until", type=float, default=None,
                   help="score only up to this time [s] (e.g. a graph bag's length, for a like-for-like comparison)")
    b.add_argument("--designs", nargs="+", default=None,
                   help=f"gains YAMLs (default: config/{DEFAULT_DESIGNS[0]} and config/{DEFAULT_DESIGNS[1]})")
    b.add_argument("--gating", nargs="+", default=list(GATING_MODES), choices=GATING_MODES,
                   help="phase gating of each design (default: both none and swing)")
    b.add_argument("--gate-ramp-time", type=float, default=None,
                   help="[s] gate ramp of gating swing (default: config/params/admittance.yaml gate_ramp_time)")
    b.add_argument("--rate", type=float, default=333.33, help="control rate [Hz] (333.33 or 1000)")
    b.add_argument("--torque-limit", type=float, default=40.0,
                   help="per-hip clip of the law [N m] (the launch file's torque_limit)")
    b.add_argument("--workers", type=int, default=2)
    b.add_argument("--out", default="results/admittance/walk", help="cache folder")
    b.add_argument("--plot", default="results/admittance/walk/admittance_walk_batch.png")
    g = sub.add_parser("bags", help="compare two bags of admittance_walk.launch.yaml")
    g.add_argument("--baseline", type=Path, required=True, help="bag with enabled:=false (no-drive)")
    g.add_argument("--assisted", type=Path, required=True, help="bag with enabled:=true")
    g.add_argument("--design", type=Path, default=None, help="gains YAML the graph ran (for the 1-DOF prediction)")
    g.add_argument("--gating", default="swing", choices=GATING_MODES,
                   help="the phase gating the assisted bag ran with (for its label)")
    g.add_argument("--label", default=None)
    g.add_argument("--drop", type=float, default=5.0)
    g.add_argument("--plot", default="results/admittance/walk/admittance_walk_graph.png")
    r = sub.add_parser("graph", help="record both bags from the launch file, then compare them")
    r.add_argument("--duration", type=float, default=25.0, help="simulated seconds per bag")
    r.add_argument("--seed", type=int, default=1)
    r.add_argument("--gating", default="swing", choices=GATING_MODES, help="the assisted bag's phase gating")
    r.add_argument("--timeout", type=float, default=600.0, help="wall seconds per bag before giving up")
    r.add_argument("--design", type=Path, default=None)
    r.add_argument("--drop", type=float, default=5.0)
    r.add_argument("--out", default="results/admittance/walk_graph")
    r.add_argument("--plot", default="results/admittance/walk/admittance_walk_graph.png")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.cmd == "batch":
        if args.duration <= args.drop + 3.0 or not args.seeds or args.workers < 1:
            print("admittance_walk_eval: need --duration > --drop + 3 s (a whole gait cycle), seeds, workers >= 1",
                  file=sys.stderr)
            return 2
        return cmd_batch(args)
    if args.cmd == "bags":
        return cmd_bags(args)
    return cmd_graph(args)


if __name__ == "__main__":
    raise SystemExit(main())
