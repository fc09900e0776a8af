"""Fault -> safe state measured on the bus (no rclpy): a recorder of every frame on a python-can bus, and the
count of control periods from a fault to the first all-zero command frames, in SYNC frames.

The measure (used by the fault tests and by benchmarks/bench_faults.py alike):
  * the **reference** is the earliest moment the bridge can know of the fault, found in the trace:
      - EMCY: the EMCY frame; bus error-passive / bus-off: the error frame;
      - drive fault without EMCY: the first TPDO whose statusword shows the fault;
      - silence (a node stops answering): the first SYNC the node leaves unanswered (the first SYNC after its
        last TPDO). Its last frame is not a reference: nothing on the bus marks a fault then;
      - heartbeat loss: the node's last heartbeat frame + the consumer timeout;
      - command watchdog: the last command + the command timeout; e-stop: the input (times from the caller);
  * the **safe state** is the point in the trace where every drive still on the bus (all but the faulted or
    silent one) has received a command frame (RPDO) with zero target torque, at or after the reference;
  * **periods** = the SYNC frames on the bus from the reference (a SYNC that is the reference counts) up to that
    point. The drives apply the zero torque at the next SYNC. Goal: periods <= 2.
The count is deterministic on the virtual bus; ``seconds`` is the same interval in the frames' own timestamps
(the sender's clock), reported beside it, never asserted on.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Callable, Iterable

import can

SYNC_COB_ID = 0x080
CIA402_FAULT_BIT = 0x0008


@dataclass(frozen=True, slots=True)
class Frame:
    t: float                  # [s] the bus's timestamp of the frame (virtual bus: the sender's time.time())
    cob_id: int
    data: bytes
    error: bool = False


@dataclass(frozen=True, slots=True)
class SafeStateMeasure:
    periods: int              # SYNC frames from the reference to the first all-zero command frames
    seconds: float            # [s] reference -> the last of those zero frames (frame timestamps)
    t_reference: float
    t_safe: float


class BusTrace:
    """Records every frame of ``bus`` (its own connection to the bus, e.g. a third python-can virtual bus on the
    channel) from a daemon thread; ``frames()`` gives them in bus order (by timestamp, stable)."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self._frames: list[Frame] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="can-trace", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                m = self.bus.recv(0.05)
            except can.CanError:
                return
            if m is not None:
                f = Frame(m.timestamp, m.arbitration_id, bytes(m.data), bool(m.is_error_frame))
                with self._lock:
                    self._frames.append(f)

    def frames(self) -> list[Frame]:
        with self._lock:
            out = list(self._frames)
        out.sort(key=lambda f: f.t)      # stable: equal stamps keep their arrival order
        return out

    def clear(self) -> None:
        with self._lock:
            self._frames.clear()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)


# --- references --------------------------------------------------------------------------------------------------
def first_index(frames: list[Frame], pred: Callable[[Frame], bool], start: int = 0) -> int | None:
    for i in range(start, len(frames)):
        if pred(frames[i]):
            return i
    return None


def index_at(frames: list[Frame], t: float) -> int:
    """Index of the first frame at or after time ``t`` (len(frames) if none)."""
    i = first_index(frames, lambda f: f.t >= t)
    return len(frames) if i is None else i


def emcy_reference(frames: list[Frame], node_id: int, after: float = -math.inf) -> int | None:
    return first_index(frames, lambda f: f.cob_id == 0x080 + node_id and f.t >= after and any(f.data[:2]))


def error_frame_reference(frames: list[Frame], after: float = -math.inf) -> int | None:
    return first_index(frames, lambda f: f.error and f.t >= after)


def statusword_fault_reference(frames: list[Frame], tpdo_cob_id: int, statusword_offset: int,
                               after: float = -math.inf) -> int | None:
    """The first TPDO (``tpdo_cob_id``) whose statusword (u16 at ``statusword_offset``) has the fault bit."""
    o = statusword_offset

    def faulted(f: Frame) -> bool:
        return (f.cob_id == tpdo_cob_id and f.t >= after and len(f.data) >= o + 2
                and int.from_bytes(f.data[o:o + 2], "little") & CIA402_FAULT_BIT != 0)
    return first_index(frames, faulted)


def silence_reference(frames: list[Frame], tpdo_cob_ids: Iterable[int]) -> int | None:
    """The first SYNC after the node's last TPDO in the trace: the first SYNC it leaves unanswered."""
    ids = set(tpdo_cob_ids)
    last = None
    for i, f in enumerate(frames):
        if f.cob_id in ids:
            last = i
    if last is None:
        return None
    return first_index(frames, lambda f: f.cob_id == SYNC_COB_ID and not f.error, last + 1)


def heartbeat_loss_reference(frames: list[Frame], node_id: int, timeout: float) -> float | None:
    """[s] the node's last heartbeat + the consumer timeout (the time the consumer can first know)."""
    t = [f.t for f in frames if f.cob_id == 0x700 + node_id and not f.error]
    return t[-1] + timeout if t else None


# --- the safe state ----------------------------------------------------------------------------------------------
def periods_to_safe(frames: list[Frame], reference: int | float, rpdo_cob_ids: Iterable[int],
                    torque_of: Callable[[bytes], int]) -> SafeStateMeasure | None:
    """SYNCs from ``reference`` (a frame index, or a time [s]) until every RPDO in ``rpdo_cob_ids`` has carried a
    zero target torque (``torque_of(data)``) at or after it; None if that never happened in the trace."""
    if isinstance(reference, int):
        if not 0 <= reference < len(frames):
            return None
        start, t_ref = reference, frames[reference].t
    else:
        start, t_ref = index_at(frames, float(reference)), float(reference)
    waiting = set(rpdo_cob_ids)
    syncs = 0
    for i in range(start, len(frames)):
        f = frames[i]
        if f.error:
            continue
        if f.cob_id == SYNC_COB_ID:
            syncs += 1
        elif f.cob_id in waiting and torque_of(f.data) == 0:
            waiting.discard(f.cob_id)
            if not waiting:
                return SafeStateMeasure(syncs, f.t - t_ref, t_ref, f.t)
    return None
