"""Tables in the form of Tables VI and VIII (markdown + csv) beside the paper's numbers, the claims, the batch vs
graph comparison, and the PNG plots of interaction torque against gait-cycle percent (matplotlib, Agg)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .claims import Claim, Results, c11_rows
from .scoring import JOINTS, PHASES, summarize

#: spec §8.2 Table VI (transparency, mean (SD) |τ_int| Nm/kg); knee/swing/no-drive printed 0.001 (†, §10 item 21)
PAPER_TABLE_VI = {
    ("hip", "stance"): {"no_drive": (0.13, 0.03), "simplified": (0.16, 0.03), "wecc": (0.08, 0.01)},
    ("hip", "swing"): {"no_drive": (0.11, 0.02), "simplified": (0.06, 0.01), "wecc": (0.07, 0.01)},
    ("hip", "whole"): {"no_drive": (0.13, 0.02), "simplified": (0.14, 0.02), "wecc": (0.08, 0.01)},
    ("knee", "stance"): {"no_drive": (0.25, 0.02), "simplified": (0.14, 0.03), "wecc": (0.07, 0.01)},
    ("knee", "swing"): {"no_drive": (0.001, 0.01), "simplified": (0.07, 0.01), "wecc": (0.07, 0.01)},
    ("knee", "whole"): {"no_drive": (0.19, 0.02), "simplified": (0.12, 0.02), "wecc": (0.07, 0.01)},
}
#: spec §8.2 Table VIII (rendering, mean (SD) |τ_int − τ*_int| Nm/kg); no-drive was not run in rendering
PAPER_TABLE_VIII = {
    ("hip", "stance"): {"simplified": (0.12, 0.02), "wecc": (0.05, 0.01)},
    ("hip", "swing"): {"simplified": (0.04, 0.01), "wecc": (0.04, 0.01)},
    ("hip", "whole"): {"simplified": (0.10, 0.02), "wecc": (0.05, 0.01)},
    ("knee", "stance"): {"simplified": (0.21, 0.02), "wecc": (0.05, 0.01)},
    ("knee", "swing"): {"simplified": (0.04, 0.01), "wecc": (0.05, 0.01)},
    ("knee", "whole"): {"simplified": (0.17, 0.02), "wecc": (0.05, 0.01)},
}
ORDER = ("no_drive", "simplified", "wecc")
LABEL = {"no_drive": "No-drive", "simplified": "Simplified", "wecc": "WECC"}
COLOR = {"no_drive": "tab:gray", "simplified": "tab:orange", "wecc": "tab:blue"}
SOURCE_LABEL = {"truth": "ground truth (simulator)", "paper": "paper's method (whole-body estimate of the logs)",
                "online": "controller's own filtered estimate"}


def _paper(table: str) -> dict:
    return PAPER_TABLE_VI if table == "VI" else PAPER_TABLE_VIII


def table_rows(res: Results, setting: str, source: str, mode: str) -> list[dict]:
    """Rows for csv: one per joint × phase × controller."""
    table = "VI" if mode == "transparency" else "VIII"
    rows = []
    for joint in JOINTS + ("backpack",):
        for phase in PHASES if joint != "backpack" else ("whole",):
            for ctrl in ORDER:
                key = (setting, ctrl, mode)
                if not res.has(key):
                    continue
                s = res.stat(key, source, joint, phase)
                pm, psd = _paper(table).get((joint, phase), {}).get(ctrl, (float("nan"), float("nan")))
                rows.append({"setting": setting, "source": source, "table": table, "mode": mode, "joint": joint,
                             "phase": phase, "controller": ctrl, "mean": s.mean, "sd": s.sd, "n_cycles": s.n,
                             "trials": len(res.groups[key]), "paper_mean": pm, "paper_sd": psd})
    return rows


def markdown_table(res: Results, setting: str, source: str, mode: str) -> str:
    table = "VI" if mode == "transparency" else "VIII"
    ctrls = [c for c in ORDER if res.has((setting, c, mode))]
    if not ctrls:
        return ""
    what = "|τ_int|" if mode == "transparency" else "|τ_int − τ*_int|"
    n = {c: len(res.groups[(setting, c, mode)]) for c in ctrls}
    head = (f"**Table {table} form — {mode}, setting `{setting}`, {SOURCE_LABEL[source]}**: mean (SD) of {what} "
            f"per gait cycle [Nm/kg, 71.6 kg]; paper in brackets. Trials: "
            + ", ".join(f"{LABEL[c]} {n[c]}" for c in ctrls) + "\n\n")
    lines = ["| Joint / phase | " + " | ".join(LABEL[c] for c in ctrls) + " | cycles |",
             "|---|" + "---|" * (len(ctrls) + 1)]
    for joint in JOINTS + ("backpack",):
        for phase in PHASES if joint != "backpack" else ("whole",):
            cells, ncyc = [], 0
            for c in ctrls:
                s = res.stat((setting, c, mode), source, joint, phase)
                ncyc = max(ncyc, s.n)
                pv = _paper(table).get((joint, phase), {}).get(c)
                ref = f" [{pv[0]:.2f} ({pv[1]:.2f})]" if pv else ""
                cells.append(s.fmt() + ref)
            lines.append(f"| {joint.capitalize()} / {phase} | " + " | ".join(cells) + f" | {ncyc} |")
    return head + "\n".join(lines) + "\n"


def claims_markdown(claims: Sequence[Claim]) -> str:
    lines = ["| Claim | Statement | Paper | Measured | Verdict |", "|---|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c.cid} | {c.statement} | {c.paper} | {c.measured} | **{c.verdict}** |")
    details = []
    for c in claims:
        if c.checks or c.note:
            details.append(f"- **{c.cid}** ({c.verdict}): " + "; ".join(
                f"{name}: {'yes' if ok else 'NO'}" for name, ok in c.checks) + (f". {c.note}" if c.note else ""))
    return "\n".join(lines) + "\n\nChecks behind each verdict:\n\n" + "\n".join(details) + "\n"


def c11_markdown(res: Results, cfg: Any) -> str:
    rows = c11_rows(res, cfg)
    if not rows:
        return ""
    lines = ["| M_virt | estimate filter | stance hip | stance knee | swing hip | swing knee | HF share | HF peak | "
             "at 80 Nm | oscillates |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| ×{r['scale']:g} | {'10 Hz' if r['filter'] else 'off'} | {r['stance_hip']:.3f} | "
                     f"{r['stance_knee']:.3f} | {r['swing_hip']:.3f} | {r['swing_knee']:.3f} | {r['hf_ratio']:.1%} | "
                     f"{r['hf_peak_hz']:.0f} Hz | {r['saturation']:.1%} | "
                     f"{'yes' if r['oscillating'] else 'no'}{' (fell)' if r['fallen'] else ''} |")
    return ("**Virtual-mass sweep (C11) and the estimate filter**, WECC transparency, ground truth [Nm/kg]:\n\n"
            + "\n".join(lines) + "\n")


def compare_rows(batch: Results, graph: Results, tolerance: float, source: str = "truth") -> list[dict]:
    """Batch vs graph for the same seed and condition: mean per joint and phase, |Δ| against ``tolerance``."""
    rows = []
    for (_setting, ctrl, mode), trials in sorted(graph.groups.items()):
        seeds = {s.seed for s in trials}
        bkey = ("nominal", ctrl, mode)
        btr = [s for s in batch.groups.get(bkey, []) if s.seed in seeds]
        if not btr:
            continue
        for joint in JOINTS:
            for phase in PHASES:
                g = summarize(np.concatenate([s.scores[source][joint][phase] for s in trials]))
                b = summarize(np.concatenate([s.scores[source][joint][phase] for s in btr]))
                d = g.mean - b.mean
                rows.append({"controller": ctrl, "mode": mode, "joint": joint, "phase": phase, "batch": b.mean,
                             "graph": g.mean, "delta": d, "ok": bool(np.isfinite(d) and abs(d) <= tolerance),
                             "seeds": sorted(seeds), "source": source})
    return rows


def compare_markdown(rows: Sequence[dict], tolerance: float, graph_meta: Sequence[dict] = ()) -> str:
    if not rows:
        return "No graph trial with a matching batch trial was found.\n"
    lines = [f"| Condition | Joint / phase | batch | graph | Δ | within ±{tolerance:g} |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {LABEL[r['controller']]} {r['mode']} | {r['joint']} / {r['phase']} | {r['batch']:.3f} | "
                     f"{r['graph']:.3f} | {r['delta']:+.3f} | {'yes' if r['ok'] else 'NO'} |")
    ok = sum(r["ok"] for r in rows)
    out = f"{ok} of {len(rows)} cells within ±{tolerance:g} Nm/kg.\n\n" + "\n".join(lines) + "\n"
    if graph_meta:
        out += "\nGraph trial timing (from the bags):\n\n| trial | time | samples | lost joint_states | " \
               "commands matched | realtime |\n|---|---|---|---|---|---|\n"
        for m in graph_meta:
            out += (f"| {m.get('trial_id')} | {m.get('time_mode')} | {m.get('rows')} | {m.get('lost_samples', 0)} | "
                    f"{m.get('cmd_matched', float('nan')):.1%} | {m.get('realtime_factor', float('nan')):.2f} |\n")
    return out


def write_csv(path: Path, rows: Sequence[dict]) -> None:
    if not rows:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow(r)


# ---------------------------------------------------------------------------------------------------------- plots
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_cycles(res: Results, setting: str, source: str, path: Path) -> Path | None:
    """Interaction torque [Nm/kg] vs gait-cycle % per condition, mean ± SD; rows hip/knee, columns the modes.
    Rendering panels also show the mean desired torque τ* (dashed)."""
    modes = [m for m in ("transparency", "rendering") if any(res.has((setting, c, m)) for c in ORDER)]
    if not modes:
        return None
    plt = _plt()
    fig, axes = plt.subplots(2, len(modes), figsize=(5.5 * len(modes), 6.5), squeeze=False, sharex=True)
    x = np.linspace(0, 100, 101)
    for col, mode in enumerate(modes):
        shares = []
        for r, joint in enumerate(JOINTS):
            ax = axes[r][col]
            des = []
            for ctrl in ORDER:
                key = (setting, ctrl, mode)
                if not res.has(key):
                    continue
                cur = [s.curves.get(f"{source}_tau", {}).get(joint) for s in res.groups[key]]
                cur = [c for c in cur if c is not None and c.size]
                if not cur:
                    continue
                c = np.concatenate(cur)
                m, sd = c.mean(axis=0), c.std(axis=0)
                ax.plot(x, m, color=COLOR[ctrl], label=f"{LABEL[ctrl]} (n={c.shape[0]})")
                ax.fill_between(x, m - sd, m + sd, color=COLOR[ctrl], alpha=0.2, lw=0)
                shares += [s.figures.get("stance_share", np.nan) for s in res.groups[key]]
                if mode == "rendering":
                    des += [s.curves["desired"][joint] for s in res.groups[key] if s.curves["desired"][joint].size]
            if des:
                ax.plot(x, np.concatenate(des).mean(axis=0), "k--", lw=1.2, label="τ* (mean, all trials)")
            if shares and np.isfinite(np.nanmean(shares)):
                ax.axvline(100 * np.nanmean(shares), color="k", lw=0.6, alpha=0.5)
            ax.axhline(0, color="k", lw=0.4)
            ax.set_title(f"{joint} — {mode}")
            ax.set_ylabel("τ_int [Nm/kg]")
            ax.grid(alpha=0.3)
            if r == 1:
                ax.set_xlabel("gait cycle [%] (heel strike to heel strike; line: toe-off)")
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"Interaction torque, setting '{setting}', {SOURCE_LABEL[source]}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plot_c11(res: Results, cfg: Any, path: Path, traces: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
             ) -> Path | None:
    """Stance error vs virtual-mass scale (C11) and, if given, the knee command with and without the filter."""
    rows = [r for r in c11_rows(res, cfg) if r["filter"]]
    if not rows:
        return None
    plt = _plt()
    ncol = 2 if traces else 1
    fig, axes = plt.subplots(1, ncol, figsize=(5.5 * ncol, 3.8), squeeze=False)
    ax = axes[0][0]
    sc = [r["scale"] for r in rows]
    for name, k in (("stance hip", "stance_hip"), ("stance knee", "stance_knee"), ("swing hip", "swing_hip"),
                    ("swing knee", "swing_knee")):
        ax.plot(sc, [r[k] for r in rows], "o-", label=name)
    for r in rows:
        if r["oscillating"]:
            ax.axvspan(r["scale"] * 0.9, r["scale"] * 1.1, color="red", alpha=0.15)
    ax.set_xscale("log")
    ax.set_xticks(sc)
    ax.set_xticks([], minor=True)
    ax.set_xticklabels([f"×{v:g}" for v in sc])
    ax.set_xlabel("M_virt / Table IV (red: oscillating)")
    ax.set_ylabel("mean |τ_int| [Nm/kg]")
    ax.set_title("C11: virtual-mass sweep, WECC transparency")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    if traces:
        ax = axes[0][1]
        for label, (t, y) in traces.items():
            ax.plot(t, y, lw=0.8, label=label)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("left knee command [Nm]")
        ax.set_title("estimate filter 10 Hz vs off (Table IV)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
