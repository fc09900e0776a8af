"""Load the finished trials of an output directory, score them and write report.md, csv tables and PNG plots."""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .claims import Results, evaluate_claims
from .protocol import TrialSpec
from .report import (
    c11_markdown,
    claims_markdown,
    compare_markdown,
    compare_rows,
    markdown_table,
    plot_c11,
    plot_cycles,
    table_rows,
    write_csv,
)
from .summary import summarize_trial
from .trial import TrialLog, trial_finished


def load_summaries(directory: Path, specs: Sequence[TrialSpec] | None, cfg: Any) -> list:
    """Summaries of the finished trials in ``directory`` (all of them, or those of ``specs`` with their digest)."""
    out = []
    if not directory.is_dir():
        return out
    if specs is None:
        ids = sorted(p.stem for p in directory.glob("*.json") if not p.name.startswith("."))
    else:
        ids = [s.trial_id for s in specs if trial_finished(directory, s)]
    cache = directory.parent / "cache" / directory.name
    key = scoring_key(cfg)
    for k, tid in enumerate(ids):
        try:
            meta = json.loads((directory / f"{tid}.json").read_text())
            # the trial's own files are in the key: a trial run again (--force) under the same spec is re-scored
            st = (directory / f"{tid}.npz").stat()
            ckey = (key, meta.get("digest"), SUMMARY_VERSION, st.st_mtime_ns, st.st_size)
            cpath = cache / f"{tid}.pkl"
            if cpath.is_file():
                with open(cpath, "rb") as f:
                    stored = pickle.load(f)
                if stored.get("key") == ckey:
                    out.append(stored["summary"])
                    continue
            log = TrialLog.load(directory, tid)
        except (OSError, ValueError, KeyError, pickle.UnpicklingError, EOFError) as exc:
            print(f"report: skipping {tid}: {exc}", file=sys.stderr)
            continue
        s = summarize_trial(log, cfg)
        out.append(s)
        cache.mkdir(parents=True, exist_ok=True)
        with open(cache / f".{tid}.tmp", "wb") as f:
            pickle.dump({"key": ckey, "summary": s}, f)
        os.replace(cache / f".{tid}.tmp", cache / f"{tid}.pkl")
        print(f"report: scored {k + 1}/{len(ids)} {tid}", file=sys.stderr)
    return out


#: bump when summarize_trial changes what it computes (invalidates the cached summaries)
SUMMARY_VERSION = 3


def scoring_key(cfg: Any) -> str:
    """Hash of the config values the per-trial summary depends on."""
    d = {k: getattr(cfg, k) for k in ("body_mass", "contact_min_duration", "oscillation_band_hz", "c3_lowpass_hz",
                                      "drop")}
    return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]


def _trace(directory: Path, tid: str, window: tuple[float, float], col: int = 1) -> tuple | None:
    try:
        log = TrialLog.load(directory, tid)
    except (OSError, ValueError, KeyError):
        return None
    t = log["t"]
    sel = (t >= window[0]) & (t <= window[1])
    return t[sel], log["cmd"][sel, col]


def write_report(cfg: Any, out: Path, specs: Sequence[TrialSpec]) -> Path:
    out = Path(out)
    img = out / "img"
    res = Results(load_summaries(out / "trials", specs, cfg))
    graph_dirs = sorted(p for p in (out / "graph").glob("*") if (p / "trial.json").is_file()) \
        if (out / "graph").is_dir() else []
    gsum = []
    for d in graph_dirs:
        try:
            gsum.append(summarize_trial(TrialLog.load(d, "trial"), cfg))
        except (OSError, ValueError, KeyError) as exc:
            print(f"report: skipping graph trial {d.name}: {exc}", file=sys.stderr)
    graph = Results(gsum)
    settings = [s for s in ("nominal", "mismatch", "overground") if any(k[0] == s for k in res.groups)]
    md = [f"# WECC experiment — generated results ({'quick smoke run' if cfg.quick else 'full protocol'})\n",
          f"Trials scored: {len(res.all) - len(res.fallen)} (fallen, not scored: {len(res.fallen)}"
          + (": " + ", ".join(s.trial_id for s in res.fallen) if res.fallen else "") + f"). Duration "
          f"{cfg.duration:g} s, first {cfg.drop:g} s dropped, {cfg.seeds} seed(s), body mass {cfg.body_mass} kg. "
          "Cells: mean (SD) over the pooled per-cycle values (both legs, all seeds).\n"]
    rows = []
    for setting in settings:
        md.append(f"\n## Setting `{setting}`\n")
        for mode in ("transparency", "rendering"):
            for src in ("truth", "paper"):
                t = markdown_table(res, setting, src, mode)
                if t:
                    md.append(t + "\n")
                rows += table_rows(res, setting, src, mode)
            rows += table_rows(res, setting, "online", mode)
        for src in ("truth", "paper"):
            p = plot_cycles(res, setting, src, img / f"wecc_cycle_{setting}_{src}.png")
            if p:
                md.append(f"![{setting} {src}](img/{p.name})\n")
    write_csv(out / "tables.csv", rows)
    claim_sets = {}
    for setting in [s for s in ("nominal", "mismatch") if s in settings]:
        claims = evaluate_claims(res, cfg, setting)
        claim_sets[setting] = claims
        md.append(f"\n## Claims (spec §9.1), setting `{setting}`\n\n" + claims_markdown(claims))
    write_csv(out / "claims.csv", [{"setting": st, "claim": c.cid, "verdict": c.verdict, "paper": c.paper,
                                    "measured": c.measured} for st, cs in claim_sets.items() for c in cs])
    c11 = c11_markdown(res, cfg)
    if c11:
        traces = {}
        for label, tid in (("estimate filter 10 Hz", "nominal__wecc__transparency__s0"),
                           ("estimate filter off", "nofilter__wecc__transparency__s0")):
            tr = _trace(out / "trials", tid, (cfg.drop + 1.0, cfg.drop + 2.0), col=1)
            if tr is not None and tr[0].size:
                traces[label] = tr
        p = plot_c11(res, cfg, img / "wecc_c11_mvirt.png", traces or None)
        md.append("\n## Virtual mass and estimate filter\n\n" + c11 + (f"\n![C11](img/{p.name})\n" if p else ""))
    if gsum:
        crow = compare_rows(res, graph, cfg.graph_tolerance)
        write_csv(out / "graph_vs_batch.csv", crow)
        md.append("\n## Node graph vs batch (same seed, ground truth)\n\n"
                  + compare_markdown(crow, cfg.graph_tolerance, [s.meta for s in gsum]))
        for src in ("truth", "paper"):
            p = plot_cycles(graph, "graph", src, img / f"wecc_cycle_graph_{src}.png")
            if p:
                md.append(f"![graph {src}](img/{p.name})\n")
        for mode in ("transparency", "rendering"):
            t = markdown_table(graph, "graph", "truth", mode)
            if t:
                md.append("\n" + t)
    speed = [s.meta.get("realtime_factor", np.nan) for s in res.all if s.source == "batch"]
    if speed:
        md.append(f"\nBatch speed: median {np.nanmedian(speed):.2f}× real time per worker "
                  f"(min {np.nanmin(speed):.2f}, max {np.nanmax(speed):.2f}).\n")
    cnt = [s.meta.get("controller_counters", {}) for s in res.all if s.controller == "wecc"]
    if cnt:
        tot = {k: sum(int(c.get(k, 0)) for c in cnt) for k in ("ticks", "slack", "hold", "flight", "invalid")}
        md.append(f"\nWECC QP over all WECC trials: {tot['ticks']} ticks, slackened velocity rows {tot['slack']}, "
                  f"held/decayed fallbacks {tot['hold']}, flight {tot['flight']}, invalid input {tot['invalid']}.\n")
    path = out / "report.md"
    path.write_text("\n".join(md), encoding="utf-8")
    (out / "summary.json").write_text(json.dumps({
        "claims": {st: {c.cid: c.verdict for c in cs} for st, cs in claim_sets.items()},
        "trials": len(res.all), "fallen": [s.trial_id for s in res.fallen], "graph_trials": len(gsum)},
        indent=1), encoding="utf-8")
    return path
