import numpy as np
import pytest

from eyehand.juggle.config import BallConfig
from eyehand.juggle.flight import simulate, summarize, vertical_closed_form


@pytest.mark.parametrize("v0", [2.0, 3.0, 4.0, 5.0])
@pytest.mark.parametrize("method", ["rk4", "dop853"])
def test_vertical_toss_matches_closed_form(v0, method):
    # Timmerman & van der Weele closed form; RK4's local error at 1 ms is O(dt^5) ~ 1e-15 m
    # per step away from the apex, and DOP853 runs at rtol=atol=1e-12: both far below 1e-9 m.
    tr = simulate([0, 0, 0], [0, 0, v0], 1.3, method=method, dt=1e-3)
    z, v = vertical_closed_form(tr.t, v0)
    assert np.abs(tr.p[:, 2] - z).max() < 1e-9
    assert np.abs(tr.v[:, 2] - v).max() < 1e-8


def test_iterative_method_is_first_order():
    # Explicit Euler's global error halves with the step; it must be far above RK4's.
    errs = []
    for dt in (2e-3, 1e-3):
        tr = simulate([0, 0, 0], [0, 0, 4.0], 1.0, method="iterative", dt=dt)
        z, _ = vertical_closed_form(tr.t, 4.0)
        errs.append(np.abs(tr.p[:, 2] - z).max())
    assert 1.8 < errs[0] / errs[1] < 2.2
    assert errs[1] > 1e-4


def test_closed_form_apex_and_no_drag_limit():
    ball = BallConfig()
    v0 = 4.0
    t_apex = ball.terminal_velocity / ball.gravity * np.arctan(v0 / ball.terminal_velocity)
    z, v = vertical_closed_form([t_apex], v0, ball)
    assert abs(v[0]) < 1e-12
    # apex from energy with drag: (v_t^2 / 2g) ln(1 + v0^2/v_t^2)
    assert z[0] == pytest.approx(ball.terminal_velocity**2 / (2 * ball.gravity)
                                 * np.log(1 + v0**2 / ball.terminal_velocity**2), rel=1e-12)
    # drag lowers the apex below the vacuum value v0^2/2g
    assert z[0] < v0**2 / (2 * ball.gravity)


def test_wind_drifts_ball_downwind_and_summary_no_drag():
    calm = summarize([0, 0, 0], [0, 0, 4.0], method="rk4")
    windy = summarize([0, 0, 0], [0, 0, 4.0], method="rk4", wind=[0.6, 0, 0])
    assert calm.range < 1e-9 and windy.range > 0.01
    # with C_d = 0 the vacuum formulas hold: T = 2 v sin / g, R = v^2 sin 2a / g
    vac = BallConfig(drag_coefficient=0.0)
    s = summarize([0, 0, 0], [1.0, 0, 4.0], vac, method="rk4")
    assert s.flight_time == pytest.approx(2 * 4.0 / 9.81, abs=1e-6)
    assert s.range == pytest.approx(2 * 4.0 * 1.0 / 9.81, abs=1e-6)
    assert s.apex == pytest.approx(16 / (2 * 9.81), abs=1e-4)


def test_magnus_topspin_pushes_ball_down():
    ball = BallConfig(magnus_coefficient=2e-3)
    plain = summarize([0, 0, 0], [2.0, 0, 3.0], ball)
    # topspin for +x travel spins about +y (top surface moves forward): ω × v points down
    top = summarize([0, 0, 0], [2.0, 0, 3.0], ball, spin=[0, 100.0, 0])
    assert top.flight_time < plain.flight_time


def test_bad_method_raises():
    with pytest.raises(ValueError, match="method"):
        simulate([0, 0, 0], [0, 0, 1], 1.0, method="euler")
