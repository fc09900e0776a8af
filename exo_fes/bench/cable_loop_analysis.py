"""Loop analysis of the hip sliding-mode rows of (11) on the cable topology (issue 6 follow-up). Prints figures.

Linearised hip loop of the rig (spec §2.4/§7.2), one leg, knee straight:
  plant      P(s) = 1 / (M s² + b s + k_g)         M = hip inertia of the leg, b = hip damping, k_g = m g l
  controller C(s) = g k1 (α + s H(s))              the linear part of (11) in degrees (g = k_e · A/unit · B_e ·
                                                   180/π N m per rad), H = the 30 Hz Butterworth of the velocity
  actuator   A(s) = 1 / ((1 + T_i s)(1 + T_c s))   current loop + cable response lag (§7.2 items 1, 5)
  torque feedback (allocator, torque_feedback_gain k_T, reference filter F = 1/(1 + T_f s)), measured one tick late:
             τ / (B_e i_u) = A (1 + k_T F) / (1 + k_T A e^{-s Δt})
  lead compensator (allocator lead_time_constant T_lead, lead_filter T_f): (1 + T_lead s)/(1 + T_f s) on i_u,
  and one tick of delay around the loop (sense → command → step).
The sign terms of (11) saturate the hip current (10 A ≈ 39 N m) in swing; saturation lowers the loop's describing
function gain, so the margin is given for gain scales 1 down to 0.3 (the worst one counts: with the PD zero at
α = 20 rad/s, a lower crossover has LESS phase lead left for the lag).

    python exo_fes/bench/cable_loop_analysis.py
"""

from __future__ import annotations

import math

import numpy as np
from exo_fes.core.allocator import AllocatorConfig
from exo_fes.core.controller import FesControllerConfig
from scipy import signal

DT = 1e-3


def hip_params() -> tuple[float, float, float]:
    c = FesControllerConfig()  # the nominal leg model of the feedforward = the rig's anthropometrics + exo links
    a = c.thigh_inertia + c.thigh_mass * c.thigh_com ** 2 + c.shank_mass * c.thigh_length ** 2
    b = c.shank_inertia + c.shank_mass * c.shank_com ** 2
    m = a + b + 2 * c.shank_mass * c.thigh_length * c.shank_com
    k_g = (c.thigh_mass * c.thigh_com + c.shank_mass * c.thigh_length) * 9.81
    return m, c.hip_damping, k_g


def loop(w: np.ndarray, t_c: float, k_t: float, t_f: float, scale: float = 1.0, lead: float = 0.0,
         lead_f: float = 0.005) -> np.ndarray:
    ctrl, alloc = FesControllerConfig(), AllocatorConfig()
    m, b, k_g = hip_params()
    s = 1j * w
    g = alloc.k_e * alloc.amps_per_unit_hip * alloc.torque_per_amp_hip * 180.0 / math.pi
    bw, aw = signal.butter(2, 2 * math.pi * 30.0, analog=True)
    h = np.polyval(bw, s) / np.polyval(aw, s)
    c = scale * g * ctrl.k1 * (ctrl.alpha + s * h)
    act = 1.0 / ((1 + 0.002 * s) * (1 + t_c * s))
    delay = np.exp(-s * DT)
    if k_t > 0:
        f = 1.0 / (1 + t_f * s)
        act = act * (1 + k_t * f) / (1 + k_t * act * delay)
    if lead > 0:
        act = act * (1 + lead * s) / (1 + lead_f * s)
    p = 1.0 / (m * s ** 2 + b * s + k_g)
    return c * act * p * delay


def margin(t_c: float, k_t: float, t_f: float, scale: float, lead: float = 0.0) -> tuple[float, float]:
    w = np.logspace(0, 3.5, 20000)
    lw = loop(w, t_c, k_t, t_f, scale, lead)
    mag = np.abs(lw)
    i = int(np.flatnonzero(mag >= 1.0)[-1])  # last gain crossover
    return float(w[i]), float(180.0 + np.degrees(np.angle(lw[i])))


def main() -> None:
    m, b, k_g = hip_params()
    print(f"hip: M = {m:.2f} kg m², b = {b} N m s/rad, k_g = {k_g:.1f} N m/rad; (11) α = 20, k1 = 0.4 (deg), "
          f"0.32 A/unit, B_e = 4 N m/A")
    print("phase margin of the hip loop [deg] (crossover rad/s), worst over gain scale 1 ... 0.3")
    heads = ("plain", "lead T_lead = T_c, T_f = 5 ms", "torque fb k_T 4, T_f 3 ms")
    print(f"{'T_c ms':>7} | " + " | ".join(f"{h:>30}" for h in heads))
    for t_c in (0.002, 0.005, 0.010, 0.020, 0.030):
        cells = []
        for k_t, t_f, lead in ((0.0, 0.0, 0.0), (0.0, 0.0, t_c), (4.0, 0.003, 0.0)):
            res = [margin(t_c, k_t, t_f, sc, lead) for sc in (1.0, 0.7, 0.5, 0.3)]
            worst = min(res, key=lambda x: x[1])
            cells.append(f"{res[0][1]:6.1f} ({res[0][0]:5.1f}), worst {worst[1]:5.1f}")
        print(f"{t_c * 1e3:7.0f} | " + " | ".join(f"{c:>30}" for c in cells))


if __name__ == "__main__":
    main()
