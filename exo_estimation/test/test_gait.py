"""Gait-state machine (spec §2): thresholds, 150 ms minimum dwell, flight floor, alpha (8) and gamma (18)."""

import math

import numpy as np
import pytest
from exo_estimation.core.gait import (
    DOUBLE_STANCE,
    FLIGHT,
    LEFT_STANCE,
    RIGHT_STANCE,
    GaitInputError,
    GaitParams,
    GaitStateMachine,
    alpha_from_forces,
)

DT = 0.003


def grf(fy, fx=0.0):
    return np.array([fx, fy])


def run(machine, forces, t0=0.0):
    """forces: list of (F_l,y, F_r,y); returns the estimates, one per DT."""
    return [machine.update(t0 + n * DT, grf(fl), grf(fr)) for n, (fl, fr) in enumerate(forces)]


def test_message_constants_match_core():
    from exo_msgs.msg import GaitState
    assert (GaitState.FLIGHT, GaitState.LEFT_STANCE, GaitState.RIGHT_STANCE, GaitState.DOUBLE_STANCE) == (
        FLIGHT, LEFT_STANCE, RIGHT_STANCE, DOUBLE_STANCE)


@pytest.mark.parametrize("fl, fr, expected", [
    (200.0, 0.0, LEFT_STANCE), (0.0, 200.0, RIGHT_STANCE), (100.0, 100.0, DOUBLE_STANCE),
    (185.0, 15.0, LEFT_STANCE),     # 7.5 % on the right: below r_lim
    (175.0, 25.0, DOUBLE_STANCE),   # 12.5 %: contact
    (15.0, 10.0, FLIGHT),           # below the 40 N floor
    (-30.0, 200.0, RIGHT_STANCE),   # a negative (pulling) reading counts as 0 N
])
def test_ratio_classification(fl, fr, expected):
    m = GaitStateMachine()
    e = m.update(0.0, grf(fl), grf(fr))
    assert e.state == expected and e.changed
    assert e.left_stance == (expected in (LEFT_STANCE, DOUBLE_STANCE))
    assert e.right_stance == (expected in (RIGHT_STANCE, DOUBLE_STANCE))


def test_absolute_classification():
    m = GaitStateMachine(GaitParams(threshold_mode="absolute", f_lim=30.0, flight_floor=10.0))
    assert m.classify(200.0, 25.0) == LEFT_STANCE
    assert m.classify(200.0, 35.0) == DOUBLE_STANCE
    assert m.classify(20.0, 25.0) == FLIGHT       # above the floor but no foot over f_lim
    # ratio mode would call 35 N of 235 N (15 %) contact too, but not 25 N of 225 (11 %) vs r_lim 0.2
    r = GaitStateMachine(GaitParams(r_lim=0.2))
    assert r.classify(200.0, 35.0) == LEFT_STANCE


def test_minimum_dwell_150ms():
    m = GaitStateMachine()
    assert m.update(0.0, grf(200), grf(0)).state == LEFT_STANCE
    # right foot loads 30 ms later: the change waits until 150 ms after the last change
    forces = [(200.0, 0.0)] * 10 + [(100.0, 100.0)] * 60
    out = run(m, forces, t0=DT)
    states = [e.state for e in out]
    t_switch = out[states.index(DOUBLE_STANCE)].t
    assert t_switch == pytest.approx(0.150, abs=DT)
    assert t_switch >= 0.150 - 1e-9
    assert sum(e.changed for e in out) == 1
    # back to LS right after the switch: held for another 150 ms (no chatter)
    later = run(m, [(200.0, 0.0)] * 60, t0=out[-1].t + DT)
    first_ls = next(e for e in later if e.state == LEFT_STANCE)
    assert first_ls.t - t_switch >= 0.150 - 1e-9
    assert first_ls.time_in_state == 0.0 and first_ls.changed


def test_noise_burst_shorter_than_dwell_after_a_change_is_ignored():
    m = GaitStateMachine()
    seq = [(200.0, 0.0)] * 10 + [(100.0, 100.0)] * 60 + [(200.0, 0.0)] * 3 + [(100.0, 100.0)] * 60
    out = run(m, seq)
    changes = [e for e in out if e.changed]
    assert [e.state for e in changes] == [LEFT_STANCE, DOUBLE_STANCE]  # the 9 ms LS blip came within the dwell


def test_walking_cycle_sequence():
    m = GaitStateMachine()
    phase = [(200.0, 0.0)] * 100 + [(100.0, 100.0)] * 100 + [(0.0, 200.0)] * 100 + [(100.0, 100.0)] * 100
    out = run(m, phase * 2)
    seq = [e.state for e in out if e.changed]
    assert seq == [LEFT_STANCE, DOUBLE_STANCE, RIGHT_STANCE, DOUBLE_STANCE] * 2


def test_flight_floor_and_recovery():
    m = GaitStateMachine(GaitParams(flight_floor=50.0))
    run(m, [(200.0, 0.0)] * 60)
    out = run(m, [(30.0, 10.0)] * 60, t0=60 * DT)
    assert out[-1].state == FLIGHT and out[-1].alpha == 0.5 and out[-1].gamma == 0.0
    assert not out[-1].left_stance and not out[-1].right_stance
    back = run(m, [(200.0, 0.0)] * 60, t0=120 * DT)
    assert back[-1].state == LEFT_STANCE


def test_alpha_values_and_continuity_in_double_stance():
    m = GaitStateMachine(GaitParams(min_dwell=0.0))
    n = 200
    fl = np.linspace(0.98, 0.02, n) * 200.0   # load moves from the left to the right foot
    out = [m.update(k * DT, grf(fl[k]), grf(200.0 - fl[k])) for k in range(n)]
    ds = [e for e in out if e.state == DOUBLE_STANCE]
    assert len(ds) > 150 and out[0].state == LEFT_STANCE and out[-1].state == RIGHT_STANCE
    alphas = np.array([e.alpha for e in ds])
    assert alphas == pytest.approx([e.left_force / 200.0 for e in ds], abs=1e-12)  # (8)
    assert np.max(np.abs(np.diff(alphas))) < 0.01  # continuous: steps only as large as the force steps
    assert all(e.alpha == 1.0 for e in out if e.state == LEFT_STANCE)
    assert all(e.alpha == 0.0 for e in out if e.state == RIGHT_STANCE)
    # at the boundary the plain alpha jumps by about r_lim (spec §10 item 9) ...
    entry = ds[0].alpha
    assert 1.0 - entry == pytest.approx(0.1, abs=0.01)
    # ... the rescaled alpha does not
    r = GaitStateMachine(GaitParams(min_dwell=0.0, alpha_rescale=True))
    out_r = [r.update(k * DT, grf(fl[k]), grf(200.0 - fl[k])) for k in range(n)]
    a_r = np.array([e.alpha for e in out_r])
    assert np.max(np.abs(np.diff(a_r))) < 0.01
    assert a_r.min() >= 0.0 and a_r.max() <= 1.0


def test_alpha_clipped_when_dwell_holds_double_stance():
    m = GaitStateMachine()
    m.update(0.0, grf(100), grf(100))
    e = m.update(DT, grf(250), grf(-20))  # right foot unloads within the dwell: still DS, alpha clipped to 1
    assert e.state == DOUBLE_STANCE and e.alpha == 1.0
    assert alpha_from_forces(0.0, 0.0) == 0.5


def test_gamma_only_in_double_stance_and_clipped():
    m = GaitStateMachine(GaitParams(min_dwell=0.0, gamma_max=0.8))
    e = m.update(0.0, grf(100, fx=-12.0), grf(100, fx=5.0))
    assert e.state == DOUBLE_STANCE and e.gamma == pytest.approx(-0.12)  # (18) F_l,x / F_l,y
    e = m.update(DT, grf(30, fx=60.0), grf(170))
    assert e.gamma == 0.8
    e = m.update(2 * DT, grf(200, fx=20.0), grf(0))
    assert e.state == LEFT_STANCE and e.gamma == 0.0


def test_bad_input_raises_and_keeps_state():
    m = GaitStateMachine()
    m.update(0.0, grf(200), grf(0))
    for bad in ([np.nan, 100.0], [0.0, math.inf]):
        with pytest.raises(GaitInputError):
            m.update(DT, np.array(bad), grf(0))
    with pytest.raises(GaitInputError):
        m.update(DT, np.zeros(3), grf(0))
    assert m.state == LEFT_STANCE
    assert m.update(2 * DT, grf(200), grf(0)).time_in_state == pytest.approx(2 * DT)


def test_time_backwards_resets():
    m = GaitStateMachine()
    run(m, [(200.0, 0.0)] * 10, t0=5.0)
    e = m.update(0.0, grf(0), grf(200))  # restarted sim: new state at once
    assert e.state == RIGHT_STANCE and e.changed and e.time_in_state == 0.0


@pytest.mark.parametrize("kwargs", [dict(threshold_mode="x"), dict(r_lim=0.6), dict(r_lim=-0.1),
                                    dict(min_dwell=-1.0), dict(flight_floor=math.nan), dict(gamma_max=-1)])
def test_bad_params(kwargs):
    with pytest.raises(ValueError):
        GaitParams(**kwargs)
