import math

import numpy as np
import pytest

from eyehand.juggle.config import default_tilt
from eyehand.juggle.plant import AxisPlant
from eyehand.juggle.velocity import AlphaBetaVelocity, FiniteDifferenceVelocity, finite_difference


def fast_move_through_wrap():
    """A 15 rad/s launch-like move whose encoder register wraps half-way through."""
    cfg = default_tilt()
    # register 4000 at θ=0: the move passes 4096 -> 0 after ~0.15 rad
    p = AxisPlant(cfg, encoder_offset=4000)
    regs, true_w = [p.register], [0.0]
    for k in range(400):
        p.step_torque(0.6 if k < 60 else (-0.6 if k < 120 else 0.0))
        regs.append(p.register)
        true_w.append(p.omega)
    return np.array(regs), np.array(true_w)


def test_move_wraps_and_naive_difference_spikes():
    regs, true_w = fast_move_through_wrap()
    assert (np.diff(regs) < -2000).any()  # the register really wraps mid-move
    naive = np.diff(regs) * 2 * np.pi / 4096 / 1e-3
    assert np.abs(naive).max() > 1000  # the report's spike: a whole revolution in 1 ms
    assert true_w.max() > 10


def test_finite_difference_handles_the_wrap():
    regs, true_w = fast_move_through_wrap()
    _, w = finite_difference(regs)
    # quantisation: one count per ms is 2π/4096/1e-3 = 1.534 rad/s; FD of a floor-quantised
    # angle is off by at most one count from the mean velocity over the step
    step_mean = np.concatenate([[0], (true_w[1:] + true_w[:-1]) / 2])
    assert np.abs(w - step_mean).max() <= 2 * np.pi / 4096 / 1e-3 + 0.05
    stream = FiniteDifferenceVelocity()
    ws = [stream.update(r)[1] for r in regs]
    np.testing.assert_allclose(ws, w)


def test_alpha_beta_is_quieter_than_raw_difference():
    regs, true_w = fast_move_through_wrap()
    _, w_fd = finite_difference(regs)
    ab = AlphaBetaVelocity(bandwidth=250.0)
    w_ab = np.array([ab.update(r)[1] for r in regs])
    # compare over the coasting tail (constant true speed) where only noise remains
    tail = slice(250, None)
    assert np.abs(w_ab[tail] - true_w[tail]).std() < 0.5 * np.abs(w_fd[tail] - true_w[tail]).std()
    assert np.abs(w_ab - true_w).max() < 5.0  # no wrap spike survives the filter


def test_alpha_beta_poles_are_critically_damped():
    ab = AlphaBetaVelocity(bandwidth=200.0)
    lam = math.exp(-0.2)
    # characteristic polynomial z^2 - (2 - α - β) z + (1 - α) = (z - λ)^2
    assert 2 - ab.alpha - ab.beta == pytest.approx(2 * lam)
    assert 1 - ab.alpha == pytest.approx(lam**2)
