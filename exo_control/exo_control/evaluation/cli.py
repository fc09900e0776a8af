"""``wecc_experiment``: the WECC protocol in the simulator, batch and node graph, scored like Tables VI and VIII.

    wecc_experiment                 # full protocol: batch trials, graph trials, report (resumes a stopped run)
    wecc_experiment --quick         # short smoke run of everything batch (graph only with --graph)
    wecc_experiment --report-only   # re-score what is in --out and rewrite the report
    wecc_experiment --no-graph      # batch trials and report only

Outputs under --out (default $EXO_ROOT/results/wecc, or results/wecc_quick with --quick): trials/<id>.npz|json,
graph/<id>/ (bag + log), report.md, tables.csv, claims.csv, graph_vs_batch.csv, img/*.png.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Sequence

import numpy as np


def default_out(quick: bool) -> Path:
    root = Path(os.environ.get("EXO_ROOT", "."))
    return root / "results" / ("wecc_quick" if quick else "wecc")


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="wecc_experiment", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--quick", action="store_true", help="short smoke run (the params file's quick: block)")
    p.add_argument("--params", type=Path, default=None, help="experiment params (default: exo_config's "
                   "params/wecc_experiment.yaml)")
    p.add_argument("--out", type=Path, default=None, help="results directory")
    p.add_argument("--workers", type=int, default=None, help="parallel batch processes (1 or 2)")
    p.add_argument("--seeds", type=int, default=None, help="seeds per condition")
    p.add_argument("--duration", type=float, default=None, help="trial length [s]")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--report-only", action="store_true", help="no trials: score what is saved, write the report")
    g.add_argument("--no-graph", action="store_true", help="skip the node-graph trials")
    g.add_argument("--graph-only", action="store_true", help="only the node-graph trials (and the report)")
    p.add_argument("--graph", action="store_true", help="with --quick: run the graph trials too")
    p.add_argument("--force", action="store_true", help="rerun trials even when finished results exist")
    return p.parse_args(argv)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        # SIGTERM (and SIGINT, which a background job inherits as ignored) stop the run like Ctrl-C: finished
        # trials are kept, the processes this command started are stopped
        signal.signal(signal.SIGTERM, _interrupt)
        signal.signal(signal.SIGINT, _interrupt)
    from .protocol import ExperimentConfig

    try:
        cfg = ExperimentConfig.load(args.params, quick=args.quick, workers=args.workers, seeds=args.seeds,
                                    duration=args.duration)
    except (ValueError, OSError) as exc:
        print(f"wecc_experiment: {exc}", file=sys.stderr)
        return 2
    out = args.out or default_out(args.quick)
    trials_dir = out / "trials"
    t0 = time.monotonic()
    specs = cfg.trials()
    status = 0
    if not (args.report_only or args.graph_only):
        from .runner import run_trials

        print(f"wecc_experiment: {len(specs)} batch trials ({sum(s.duration for s in specs):.0f} simulated s) "
              f"-> {trials_dir}, {cfg.workers} worker(s)", file=sys.stderr)
        rep = run_trials(specs, trials_dir, workers=int(cfg.workers), force=args.force)
        print(f"batch: {len(rep.done)} run, {len(rep.skipped)} resumed, {len(rep.failed)} failed "
              f"in {rep.wall_time:.0f} s", file=sys.stderr)
        if rep.interrupted:
            return 130
        if rep.failed:
            status = 1
    run_graph = not (args.report_only or args.no_graph) and (not args.quick or args.graph or args.graph_only)
    if run_graph:
        from .graph import run_graph_trials

        gspecs = cfg.graph_trials()
        print(f"wecc_experiment: {len(gspecs)} graph trials of {cfg.graph_duration:g} s", file=sys.stderr)
        grep = run_graph_trials(gspecs, out / "graph", cfg, force=args.force)
        if grep.interrupted:
            return 130
        if grep.failed:
            status = 1
    from .make_report import write_report

    path = write_report(cfg, out, specs)
    print(f"report: {path}  ({time.monotonic() - t0:.0f} s)", file=sys.stderr)
    return status


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
