"""Sensor models of the exoskeleton (pure numpy): what the CAN bridge would read from the hardware.

- encoders: joint angle quantized to ``encoder_resolution``; velocity with white noise;
- backpack IMU: pitch and pitch rate with white noise;
- strain gauges (WECC spec §1.2, §9.2): link-side torque plus white noise, quantized to the stated resolution
  (0.3 Nm hip, 0.1 Nm knee);
- foot forces: the ground reaction force per foot [x, y] with white noise.

Noise comes from the simulator's seeded numpy Generator, drawn in blocks (vectorized, no per-tick RNG call), so a
seed gives identical samples.
"""

from __future__ import annotations

import numpy as np
from exo_common.samples import SensorSample

_BLOCK = 2048
# noise columns: gauge 0-3, joint velocity 4-7, pitch 8, rate 9, grf 10-13
_NCOL = 14


def quantize(x: np.ndarray, resolution: np.ndarray) -> np.ndarray:
    """Round to the nearest multiple of the resolution (entries with resolution 0 pass through)."""
    res = np.asarray(resolution, dtype=float)
    safe = np.where(res > 0.0, res, 1.0)
    return np.where(res > 0.0, np.round(x / safe) * safe, x)


class SensorModel:
    def __init__(self, cfg) -> None:
        self.gauge_res = np.asarray(cfg.gauge_resolution, dtype=float)
        self.enc_res = np.full(4, float(cfg.encoder_resolution))
        # hot path: round(x / res) * res with the divisions and the zero-resolution masks done once here
        self._quant = [(r, np.where(r > 0.0, 1.0 / np.where(r > 0.0, r, 1.0), 0.0), bool(np.all(r > 0.0)))
                       for r in (self.gauge_res, self.enc_res)]
        self._std = np.concatenate((np.asarray(cfg.gauge_noise, float), np.full(4, cfg.encoder_velocity_noise),
                                    [cfg.imu_pitch_noise, cfg.imu_rate_noise], np.full(4, cfg.foot_force_noise)))
        self._rng = np.random.default_rng(0)
        self._noise = np.zeros((_BLOCK, _NCOL))
        self._i = _BLOCK

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._i = _BLOCK

    def _draw(self) -> None:
        """The next block of noise rows, and per sensor its columns (row views; the IMU's as Python floats)."""
        self._noise = b = self._rng.standard_normal((_BLOCK, _NCOL)) * self._std
        self._cols = (b[:, 0:4], b[:, 4:8], b[:, 8].tolist(), b[:, 9].tolist(), b[:, 10:12], b[:, 12:14])
        self._i = 0

    def _row(self) -> np.ndarray:
        if self._i >= _BLOCK:
            self._draw()
        row = self._noise[self._i]
        self._i += 1
        return row

    def _quantize(self, x: np.ndarray, which: int) -> np.ndarray:
        res, inv, all_pos = self._quant[which]
        if all_pos:     # rint(x / res) res; rint: the ufunc behind np.round, without its wrapper
            return np.multiply(np.rint(np.multiply(x, inv)), res)
        return quantize(x, res)

    def measure(self, t: float, q7: np.ndarray, v7: np.ndarray, tau_link: np.ndarray, grf_l: np.ndarray,
                grf_r: np.ndarray) -> SensorSample:
        if self._i >= _BLOCK:
            self._draw()
        i = self._i
        self._i = i + 1
        n_gauge, n_qd, n_pitch, n_rate, n_gl, n_gr = self._cols
        add = np.add     # the ufunc without the operator dispatch: x + noise
        return SensorSample(t, self._quantize(q7[3:7], 1), add(v7[3:7], n_qd[i]),
                            self._quantize(add(tau_link, n_gauge[i]), 0), float(q7[2]) + n_pitch[i],
                            float(v7[2]) + n_rate[i], add(grf_l, n_gl[i]), add(grf_r, n_gr[i]))
