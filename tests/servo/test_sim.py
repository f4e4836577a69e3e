"""Closed-loop properties of the free-flying camera (Chaumette & Hutchinson 2006)."""

import numpy as np
import pytest

from eyehand.servo.laws import AdaptiveGain
from eyehand.servo.se3 import inv_pose, matrix_from_theta_u, pose_from_translation_theta_u, theta_u_from_matrix
from eyehand.servo.sim import ServoConfig, run_servo

GOAL = pose_from_translation_theta_u([0.0, 0.0, 0.3], [0.0, 0.0, 0.0])


def look_at(o_p_c, roll=0.0):
    """c_T_o for a camera at o_p_c (tile frame) looking at the tile centre, then rolled."""
    z = -np.asarray(o_p_c, float) / np.linalg.norm(o_p_c)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    o_T_c = np.eye(4)
    o_T_c[:3, :3] = np.column_stack([x, np.cross(z, x), z]) @ matrix_from_theta_u([0, 0, roll])
    o_T_c[:3, 3] = o_p_c
    return inv_pose(o_T_c)


def squared_errors(result):
    return np.array([s.error for s in result.trajectory])


def test_ideal_lateral_translation_decays_exactly():
    # Fronto-parallel tile, pure sideways offset: e lies in the range of the exact L, and
    # the twist it commands is a pure translation, so each step multiplies e by exactly
    # (1 − λ dt): the squared error by (1 − λ dt)².
    start = pose_from_translation_theta_u([0.04, -0.02, 0.3], [0, 0, 0])
    r = run_servo(start, GOAL, ServoConfig(gain=2.0, dt=0.05, tol=1e-12, max_iter=1000))
    assert r.converged
    np.testing.assert_allclose(squared_errors(r)[1:] / squared_errors(r)[:-1], (1 - 0.1) ** 2, atol=1e-9)


@pytest.mark.parametrize("law", ["ibvs", "pbvs"])
def test_ideal_case_squared_error_ratio_is_one_minus_lambda_dt_squared(law):
    # General 6-DOF start, exact interaction (current matrix, true depths) or exact pose:
    # de/dt = −λ e holds in continuous time; the one-step ratio departs from (1 − λ dt)²
    # only by the O((λ dt)²) curvature of the exponential map and of the projection.
    start = pose_from_translation_theta_u([0.05, -0.03, 0.4], np.radians([8, -6, 20]))
    lam, dt = 1.0, 0.01
    r = run_servo(start, GOAL, ServoConfig(law=law, gain=lam, dt=dt, tol=1e-8, max_iter=3000))
    assert r.converged
    e2 = squared_errors(r)
    assert np.max(np.abs(e2[1:] / e2[:-1] - (1 - lam * dt) ** 2)) < 1e-3


def test_pbvs_cd_T_c_moves_the_camera_on_a_straight_line():
    # 0.5 m move with a 40° roll and a view-angle change. In continuous time c*t_c decays
    # along its own direction; the per-step screw of exp(v dt) bends the path by
    # about λ dt θ |t| / 4 (0.3 mm at λ dt = 0.01 here).
    o_p_c = np.array([0.2, -0.15, -0.72])
    goal_p = np.array([0.0, 0.0, -0.3])
    o_p_c = goal_p + 0.5 * (o_p_c - goal_p) / np.linalg.norm(o_p_c - goal_p)
    start = look_at(o_p_c, np.radians(40))
    paths = {}
    for law in ("cd_T_c", "c_T_o"):
        r = run_servo(start, GOAL, ServoConfig(law="pbvs", pbvs_law=law, gain=1.0, dt=0.01, max_iter=3000))
        assert r.converged
        p = np.array([s.o_t_c for s in r.trajectory])
        d = (goal_p - o_p_c) / 0.5
        paths[law] = np.linalg.norm((p - o_p_c) - np.outer((p - o_p_c) @ d, d), axis=1).max()
    assert paths["cd_T_c"] <= 1e-3
    # the other law straightens the target's image path instead, and bends the camera's
    assert paths["c_T_o"] > 0.01


def test_180_degrees_about_the_optical_axis():
    # Chaumette's counter-example: with the current matrix IBVS commands a pure backward
    # translation (the image points shrink toward the centre instead of turning), with the
    # mean matrix the error lies in the null space of L̂⁺ and the camera does not move.
    start = pose_from_translation_theta_u([0.0, 0.0, 0.3], [0.0, 0.0, np.pi])
    cur = run_servo(start, GOAL, ServoConfig(interaction="current", max_iter=500))
    assert not cur.converged and "retreating" in cur.stop_reason
    v = np.array(cur.first_velocity)
    assert v[2] < 0 and np.allclose(v[[0, 1, 3, 4, 5]], 0, atol=1e-9)
    z = [-s.o_t_c[2] for s in cur.trajectory]
    assert np.all(np.diff(z) > 0)  # the camera moves away at every step
    mean = run_servo(start, GOAL, ServoConfig(interaction="mean", max_iter=500))
    assert not mean.converged and "stalled" in mean.stop_reason
    assert np.allclose(mean.first_velocity, 0, atol=1e-12)
    for r in (cur, mean):
        assert any("optical axis" in w for w in r.warnings)
    # PBVS just turns
    assert run_servo(start, GOAL, ServoConfig(law="pbvs", max_iter=500)).converged


@pytest.mark.parametrize("law", ["ibvs", "pbvs"])
def test_rendered_image_in_the_loop_converges(law):
    # Corners detected in 640×480 renders; depths/poses from solvePnP on them.
    start = pose_from_translation_theta_u([0.03, -0.02, 0.4], np.radians([8, -6, 15]))
    r = run_servo(start, GOAL, ServoConfig(law=law, image="rendered", gain=2.0, dt=0.05, max_iter=300))
    assert r.converged, r.stop_reason
    exact = run_servo(start, GOAL, ServoConfig(law=law, image="exact", gain=2.0, dt=0.05, max_iter=300))
    # same law, same first twist up to the detector's sub-pixel error
    np.testing.assert_allclose(r.first_velocity, exact.first_velocity, atol=2e-3)


def rotation_to_goal_deg(result, cd_T_o):
    c_T_o = np.array(result.c_T_o_final)
    return float(np.degrees(np.linalg.norm(theta_u_from_matrix(c_T_o[:3, :3] @ cd_T_o[:3, :3].T))))


TUTORIAL_GOAL = pose_from_translation_theta_u([0.0, 0.0, 0.75], [0.0, 0.0, 0.0])


@pytest.mark.parametrize("roll, law", [(50, "ibvs"), (50, "pbvs"), (120, "ibvs"), (120, "pbvs"), (170, "pbvs")])
def test_rendered_loop_keeps_corner_identity_under_any_roll(roll, law):
    # ViSP's tutorial start (0.15, −0.1, 1 m; θu 10°, −10°, roll) with the roll varied. A
    # square is symmetric under quarter turns: ordered by image position alone, the
    # corners come out a quarter-turn off and the loop "converges" 90° (or 180°) from the
    # taught pose. The mark by one corner fixes the labels in the first frame.
    start = pose_from_translation_theta_u([0.15, -0.1, 1.0], np.radians([10.0, -10.0, roll]))
    config = ServoConfig(law=law, image="rendered", side=0.2, gain=3.0, dt=0.04, max_iter=400, record=False)
    r = run_servo(start, TUTORIAL_GOAL, config)
    assert r.converged, r.stop_reason
    # tol 1e-6 on ‖s − s*‖² leaves ~0.1° and ~2 mm (sub-pixel corner noise through solvePnP)
    assert rotation_to_goal_deg(r, TUTORIAL_GOAL) < 0.5
    np.testing.assert_allclose(np.array(r.c_T_o_final)[:3, 3], TUTORIAL_GOAL[:3, 3], atol=5e-3)
    exact = run_servo(start, TUTORIAL_GOAL, ServoConfig(law=law, image="exact", side=0.2, gain=3.0, dt=0.04,
                                                        max_iter=1, record=False))
    # the first twist is the exact-image one (ω_z of the right sign and size), up to the
    # detector's sub-pixel error, which IBVS far from the goal amplifies to ~1 % (a wrong
    # labelling changes the twist by 100 %)
    v_exact = np.asarray(exact.first_velocity)
    np.testing.assert_allclose(r.first_velocity, v_exact, rtol=0, atol=0.02 * np.abs(v_exact).max())


def test_ibvs_at_170_degrees_of_roll_retreats_in_both_image_modes():
    # Chaumette's counter-example, not a labelling fault: the exact-image loop retreats too.
    start = pose_from_translation_theta_u([0.15, -0.1, 1.0], np.radians([10.0, -10.0, 170.0]))
    for image in ("exact", "rendered"):
        r = run_servo(start, TUTORIAL_GOAL, ServoConfig(image=image, side=0.2, gain=1.0, dt=0.04, record=False))
        assert not r.converged and "retreating" in r.stop_reason and r.warnings


def test_visibility_stop_has_a_reason():
    start = pose_from_translation_theta_u([0.03, 0.0, 0.4], [0, 0, 0])
    r = run_servo(start, GOAL, ServoConfig(margin=200.0))
    assert not r.converged and "left the 640x480 image" in r.stop_reason


def test_adaptive_gain_and_saturation():
    start = pose_from_translation_theta_u([0.05, -0.03, 0.45], np.radians([5, -5, 20]))
    slow = run_servo(start, GOAL, ServoConfig(gain=0.5, max_iter=3000))
    fast = run_servo(start, GOAL, ServoConfig(adaptive=AdaptiveGain(4.0, 0.5, 30.0), max_iter=3000))
    assert slow.converged and fast.converged and fast.iterations < slow.iterations
    sat = run_servo(start, GOAL, ServoConfig(gain=4.0, max_linear=0.05, max_angular=0.2, max_iter=3000))
    v = np.array([s.velocity for s in sat.trajectory])
    assert sat.converged
    # each axis within its bound (ViSP's per-axis saturation), and the bound is reached
    assert np.abs(v[:, :3]).max() == pytest.approx(0.05, abs=1e-12)
    assert np.abs(v[:, 3:]).max() <= 0.2 + 1e-12


def test_bad_config_and_goal():
    with pytest.raises(ValueError, match="law"):
        ServoConfig(law="vvs")
    with pytest.raises(ValueError, match="dt"):
        ServoConfig(dt=0)
    behind = pose_from_translation_theta_u([0.0, 0.0, -0.3], [0, 0, 0])
    with pytest.raises(ValueError, match="goal view"):
        run_servo(GOAL, behind)
