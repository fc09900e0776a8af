"""Bus-load budget of a CANopen cycle (DESIGN.md "CAN arithmetic"). No rclpy.

Worst-case bit stuffing, 11-bit identifiers: a frame with n data bytes costs 47 + 8n + floor((33 + 8n) / 4) bits
(135 at 8 bytes, 115 at 6, 95 at 4, 55 for an empty SYNC).
"""

from __future__ import annotations

from dataclasses import dataclass


class BusLoadError(ValueError):
    """The configured cycle does not fit the bus under the ceiling."""


def frame_bits(n_bytes: int) -> int:
    """Worst-case length in bits of a classic CAN frame with an 11-bit identifier and n data bytes."""
    if not 0 <= n_bytes <= 8:
        raise ValueError(f"a classic CAN frame carries 0..8 data bytes, not {n_bytes}")
    return 47 + 8 * n_bytes + (33 + 8 * n_bytes) // 4


@dataclass(frozen=True, slots=True)
class Stream:
    """Frames of one kind: ``count`` frames of ``n_bytes`` each, ``rate`` times per second."""

    name: str
    n_bytes: int
    count: int
    rate: float

    @property
    def frames_per_second(self) -> float:
        return self.count * self.rate

    @property
    def bits_per_second(self) -> float:
        return self.frames_per_second * frame_bits(self.n_bytes)


@dataclass(frozen=True)
class BusBudget:
    bitrate: float
    streams: tuple[Stream, ...]

    @property
    def frames_per_second(self) -> float:
        return sum(s.frames_per_second for s in self.streams)

    @property
    def bits_per_second(self) -> float:
        return sum(s.bits_per_second for s in self.streams)

    @property
    def load(self) -> float:
        return self.bits_per_second / self.bitrate

    def report(self) -> str:
        lines = [f"CAN bus budget at {self.bitrate / 1e3:.0f} kbit/s (worst-case stuffing, 11-bit ids):"]
        for s in self.streams:
            lines.append(f"  {s.name:<28} {s.count:>2} x {s.n_bytes} B ({frame_bits(s.n_bytes):>3} bit) at "
                         f"{s.rate:7.1f} Hz = {s.frames_per_second:7.0f} frames/s "
                         f"{s.bits_per_second / 1e3:7.1f} kbit/s")
        lines.append(f"  total {self.frames_per_second:.0f} frames/s, {self.bits_per_second / 1e3:.1f} kbit/s, "
                     f"load {100 * self.load:.1f} %")
        return "\n".join(lines)

    def check(self, ceiling: float) -> None:
        """Refuse a configuration whose load exceeds ``ceiling`` (0..1)."""
        if self.load > ceiling:
            raise BusLoadError(f"bus load {100 * self.load:.1f} % exceeds the ceiling {100 * ceiling:.0f} % "
                               f"({self.frames_per_second:.0f} frames/s at {self.bitrate / 1e3:.0f} kbit/s): "
                               "lower the cycle rate, trim the PDO map, or use a second bus\n" + self.report())


def cycle_budget(bitrate: float, rate: float, n_drives: int, tpdo_bytes: list[int], rpdo_bytes: list[int],
                 sensor_pdos: list[tuple[str, int, int]] = (), heartbeat_period: float = 0.0,
                 n_heartbeat_nodes: int = 0) -> BusBudget:
    """Budget of one SYNC cycle per ``1/rate`` s: SYNC, per-drive TPDOs and RPDOs, sensor TPDOs
    ``(name, bytes, every_n_sync)`` and heartbeats (1 byte each, ``heartbeat_period`` s, 0 = off)."""
    if bitrate <= 0 or rate <= 0:
        raise ValueError("bitrate and cycle rate must be positive")
    streams = [Stream("SYNC", 0, 1, rate)]
    for i, n in enumerate(tpdo_bytes):
        streams.append(Stream(f"drive TPDO{i + 1}", n, n_drives, rate))
    for i, n in enumerate(rpdo_bytes):
        streams.append(Stream(f"drive RPDO{i + 1}", n, n_drives, rate))
    for name, n, every in sensor_pdos:
        streams.append(Stream(f"sensor {name} (1/{every} SYNC)", n, 1, rate / every))
    if heartbeat_period > 0 and n_heartbeat_nodes > 0:
        streams.append(Stream("heartbeat", 1, n_heartbeat_nodes, 1.0 / heartbeat_period))
    return BusBudget(float(bitrate), tuple(streams))
