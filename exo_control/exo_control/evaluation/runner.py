"""Run many batch trials: at most 2 worker processes (the machine has 2 cores), a progress bar over simulated
seconds, each finished trial written at once (npz + json), and resume: a trial whose json exists with the same
spec digest is skipped, so an interrupted run (Ctrl-C, a killed process) loses at most the trials in flight."""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence, TextIO

from .protocol import TrialSpec
from .trial import run_batch_trial, trial_finished

_progress_queue = None


def _init_worker(q) -> None:
    global _progress_queue
    _progress_queue = q
    # numpy/BLAS threads would oversubscribe the 2 cores shared with the other worker
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _run_one(spec_dict: dict, out_dir: str) -> dict:
    spec = TrialSpec.from_dict(spec_dict)

    def report(done: float) -> None:
        if _progress_queue is not None:
            try:
                _progress_queue.put_nowait((spec.trial_id, done))
            except Exception:  # a full or closed queue must never stop a trial
                pass

    log = run_batch_trial(spec, progress=report)
    log.save(out_dir, spec.trial_id)
    return {"trial_id": spec.trial_id, "fallen": log.meta["fallen"], "realtime_factor": log.meta["realtime_factor"],
            "wall_time": log.meta["wall_time_total"]}


@dataclass
class RunReport:
    done: list[str]
    skipped: list[str]
    failed: dict[str, str]
    interrupted: bool
    wall_time: float


class ProgressBar:
    """One line ``[#####.....] 42 % 1234/2900 sim-s  3/47 trials  eta 12:03`` on a TTY (``\\r``), else a line
    every ``line_period`` s."""

    def __init__(self, total: float, n_trials: int, out: TextIO | None = None, width: int = 30,
                 line_period: float = 15.0) -> None:
        out = sys.stderr if out is None else out
        self.total, self.n_trials, self.out, self.width = max(total, 1e-9), n_trials, out, width
        self.t0 = time.monotonic()
        self.tty = hasattr(out, "isatty") and out.isatty()
        self.line_period = line_period
        self._last_line = 0.0

    def show(self, done: float, finished: int, note: str = "", force: bool = False) -> None:
        frac = min(max(done / self.total, 0.0), 1.0)
        el = time.monotonic() - self.t0
        eta = el * (1 - frac) / frac if frac > 1e-3 else float("nan")
        fill = int(round(frac * self.width))
        eta_s = f"{int(eta // 60):d}:{int(eta % 60):02d}" if eta == eta else "--:--"
        text = (f"[{'#' * fill}{'.' * (self.width - fill)}] {frac:4.0%} {done:6.0f}/{self.total:.0f} sim-s  "
                f"{finished}/{self.n_trials} trials  elapsed {int(el // 60)}:{int(el % 60):02d}  eta {eta_s} {note}")
        if self.tty:
            self.out.write("\r" + text[:150].ljust(150))
            self.out.flush()
        elif force or el - self._last_line >= self.line_period:
            self._last_line = el
            self.out.write(text + "\n")
            self.out.flush()

    def close(self) -> None:
        if self.tty:
            self.out.write("\n")
            self.out.flush()


def run_trials(specs: Sequence[TrialSpec], out_dir: str | Path, workers: int = 2, out: TextIO | None = None,
               force: bool = False) -> RunReport:
    """Run every spec not yet finished in ``out_dir``; returns what was done, skipped and failed."""
    out = sys.stderr if out is None else out
    if not 1 <= workers <= 2:
        raise ValueError("workers must be 1 or 2 (2 cores shared by everyone)")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    todo = [s for s in specs if force or not trial_finished(out_dir, s)]
    skipped = [s.trial_id for s in specs if s not in todo]
    t0 = time.monotonic()
    if skipped:
        out.write(f"resume: {len(skipped)} of {len(specs)} trials already in {out_dir}, skipped\n")
    if not todo:
        return RunReport([], skipped, {}, False, 0.0)
    total = sum(s.duration for s in todo)
    bar = ProgressBar(total, len(todo), out)
    ctx = mp.get_context("spawn")
    manager = ctx.Manager() if workers > 1 else None
    q = manager.Queue() if manager is not None else None
    progress: dict[str, float] = {}
    done, failed = [], {}
    finished_sim = 0.0
    interrupted = False
    bar.show(0.0, 0, force=True)
    if workers == 1:
        from . import runner as _self

        _self._progress_queue = None
        try:
            for s in todo:
                def report(x: float, s=s, base=finished_sim) -> None:
                    progress[s.trial_id] = x
                    bar.show(base + x, len(done))
                try:
                    log = run_batch_trial(s, progress=report)
                    log.save(out_dir, s.trial_id)
                    done.append(s.trial_id)
                except Exception as exc:  # one broken trial must not lose the others
                    failed[s.trial_id] = f"{type(exc).__name__}: {exc}"
                    out.write(f"\ntrial {s.trial_id} failed: {failed[s.trial_id]}\n")
                finished_sim += s.duration
                progress.pop(s.trial_id, None)
                bar.show(finished_sim, len(done), f"last: {s.trial_id}", force=True)
        except KeyboardInterrupt:
            interrupted = True
        bar.close()
        return RunReport(done, skipped, failed, interrupted, time.monotonic() - t0)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(q,))
    futures: dict[Future, TrialSpec] = {}
    try:
        for s in todo:
            futures[pool.submit(_run_one, s.to_dict(), str(out_dir))] = s
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
            while True:
                try:
                    tid, x = q.get_nowait()
                except (queue.Empty, OSError, EOFError):
                    break
                progress[tid] = x
            for f in finished:
                s = futures[f]
                progress.pop(s.trial_id, None)
                finished_sim += s.duration
                try:
                    r = f.result()
                    done.append(s.trial_id)
                    note = f"last: {s.trial_id} ({r['realtime_factor']:.1f}x rt{', FELL' if r['fallen'] else ''})"
                except Exception as exc:
                    failed[s.trial_id] = f"{type(exc).__name__}: {exc}"
                    note = f"FAILED: {s.trial_id}"
                    out.write(f"\ntrial {s.trial_id} failed: {failed[s.trial_id]}\n"
                              f"{''.join(traceback.format_exception(exc))[-2000:]}\n")
                bar.show(finished_sim + sum(progress.values()), len(done), note, force=True)
            bar.show(finished_sim + sum(progress.values()), len(done))
    except KeyboardInterrupt:
        interrupted = True
        out.write("\ninterrupted: finished trials are saved; run the same command again to resume\n")
        for f in futures:
            f.cancel()
        # the trials in flight are lost anyway: stop our own workers (by PID) instead of waiting for them
        for proc in list(getattr(pool, "_processes", {}).values()):
            if proc.is_alive():
                proc.terminate()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        manager.shutdown()
        bar.close()
    return RunReport(done, skipped, failed, interrupted, time.monotonic() - t0)
