import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eyehand.robot import dh, ik_analytic, model
from eyehand.robot.kinematics import ArmKinematics
from eyehand.robot.pinmodel import load_arm_model
from eyehand.robot.workspace import (
    manipulability_dexterity,
    position_jacobian_batch,
    reachable_workspace,
    workspace_map,
)

RNG = np.random.default_rng(42)
Q = RNG.uniform(model.JOINT_LIMITS[:, 0], model.JOINT_LIMITS[:, 1], size=(200, 5))


@pytest.fixture(scope="module")
def kin():
    return ArmKinematics()


def test_dh_forward_kinematics_equals_urdf(kin):
    for q in Q:
        # both are products of exact rotations: agreement to round-off
        np.testing.assert_allclose(dh.dh_tool_pose(q), kin.pose(q), atol=1e-12)


def test_analytic_ik_recovers_every_configuration(kin):
    for q in Q:
        base_T_tool = kin.pose(q)
        p, pitch, roll = ik_analytic.task_from_pose(base_T_tool)
        sol = ik_analytic.solve(p, pitch, roll)
        assert sol.ok
        # the configuration we started from is one of the branches
        assert np.min(np.linalg.norm(sol.solutions - q, axis=1)) < 1e-9
        for qs in sol.solutions:
            assert model.within_limits(qs)
            # every other branch reaches the same pose
            np.testing.assert_allclose(kin.pose(qs), base_T_tool, atol=1e-9)


def test_batch_equals_single():
    poses = [dh.dh_tool_pose(q) for q in Q[:50]]
    tasks = [ik_analytic.task_from_pose(T) for T in poses]
    p = np.array([t[0] for t in tasks])
    q, valid, reason = ik_analytic.solve_batch(p, [t[1] for t in tasks], [t[2] for t in tasks])
    assert np.all(reason == ik_analytic.OK)
    for i, t in enumerate(tasks):
        single = ik_analytic.solve(*t)
        # scalar math and numpy may differ in the last bit
        np.testing.assert_allclose(single.solutions, q[i][valid[i]], atol=1e-12)
        names = [f"{b}/{e}" for (b, e), ok in zip(ik_analytic.BRANCHES, valid[i]) if ok]
        assert list(single.branches) == names


def test_task_pose_round_trip():
    T = ik_analytic.pose_from_task([0.2, -0.1, 0.15], 0.7, -1.2)
    p, pitch, roll = ik_analytic.task_from_pose(T)
    np.testing.assert_allclose([*p, pitch, roll], [0.2, -0.1, 0.15, 0.7, -1.2], atol=1e-12)
    # pitch pi/2 points the approach axis straight down
    np.testing.assert_allclose(ik_analytic.pose_from_task([0.2, 0, 0], np.pi / 2, 0)[:3, 2],
                               [0, 0, -1], atol=1e-15)


def test_unreachable_targets_say_why():
    far = ik_analytic.solve([0.5, 0.0, 0.2], 0.0)
    assert not far.ok and far.reason.startswith("out of reach")
    # reachable distance but behind the base with roll 0: the back branch needs roll -pi
    blocked = ik_analytic.solve([-0.3, 0.0, 0.127], 0.0, 0.0)
    assert not blocked.ok and blocked.reason.startswith("joint limits")
    assert "wrist_roll" in blocked.reason
    with pytest.raises(ValueError, match="no IK solution"):
        far.closest_to(np.zeros(5))
    with pytest.raises(ValueError, match="p must be"):
        ik_analytic.solve([0.1, 0.2], 0.0)


def test_stretched_arm_straight_up_is_reached_exactly():
    # zero pose: tool 0.5403 m up, approach +z, i.e. pitch -pi/2 in the world convention
    sol = ik_analytic.solve([0, 0, 0.5403], -np.pi / 2, 0.0)
    assert sol.ok
    np.testing.assert_allclose(sol.closest_to(np.zeros(5)), 0, atol=1e-7)


def test_closed_form_jacobian_matches_pinocchio(kin):
    jac = position_jacobian_batch(Q[:30])
    for q, j in zip(Q[:30], jac):
        np.testing.assert_allclose(j, kin.jacobian(q)[:3], atol=1e-12)


def test_manipulability_and_dexterity_against_singular_values(kin):
    w, d = manipulability_dexterity(Q[:30])
    for q, wi, di in zip(Q[:30], w, d):
        jv = kin.jacobian(q)[:3]
        assert wi == pytest.approx(np.sqrt(np.linalg.det(jv @ jv.T)), rel=1e-9, abs=1e-15)
        s = np.linalg.svd(jv, compute_uv=False)
        assert di == pytest.approx(s[-1] / s[0], rel=1e-9)


def test_singularity_measures(kin):
    # elbow straight (q3 = 0): shoulder and elbow move the wrist point the same way
    stretched = kin.singularity(np.array([0.3, 0.4, 0.0, 0.5, 0.1]))
    assert stretched.near_singular and stretched.sigma_min < 1e-12
    bent = kin.singularity(np.array([0.3, 0.4, 1.0, 0.5, 0.1]))
    assert not bent.near_singular
    # the task Jacobian is square: sqrt(det(J J^T)) = |det J|
    jac = kin.task_jacobian(np.array([0.3, 0.4, 1.0, 0.5, 0.1]))
    assert bent.sqrt_det_jjt == pytest.approx(abs(np.linalg.det(jac)), rel=1e-9)


def test_numerical_ik_from_random_starts(kin):
    rng = np.random.default_rng(7)
    results = []
    for _ in range(40):
        target = kin.pose(kin.random_configuration(rng))
        res = kin.solve_ik(target, q0=kin.random_configuration(rng), rng=rng)
        results.append(res)
        if res.success:
            assert res.position_error < 1e-9 and res.rotation_error < 1e-9
            assert np.all(res.q >= kin.lower) and np.all(res.q <= kin.upper)
    assert sum(r.success for r in results) >= 39


def test_numerical_ik_on_the_rail_model():
    kin = ArmKinematics(load_arm_model(rail=True))
    rng = np.random.default_rng(3)
    q = kin.random_configuration(rng)
    res = kin.solve_ik(kin.pose(q), rng=rng)
    assert res.success and res.position_error < 1e-9


def test_workspace_maps_and_extent():
    ws = reachable_workspace(5000, seed=1)
    reach = model.UPPER_ARM + model.FOREARM + model.WRIST_TO_TOOL
    assert ws.max_reach_from_shoulder <= reach + 1e-12
    assert ws.max_reach_from_shoulder > 0.95 * reach
    m = workspace_map("xz", n=21)
    assert 0 < m.reachable_fraction < 1
    assert np.nanmax(m.dexterity) <= 1.0
    # outside the reach sphere about the shoulder nothing is reachable
    x, z = np.meshgrid(m.axis1, m.axis2)
    outside = np.hypot(x, z - model.SHOULDER_HEIGHT) > reach + 1e-9
    assert np.all(np.isnan(m.manipulability[outside]))
    with pytest.raises(ValueError, match="plane"):
        workspace_map("yz")


@settings(max_examples=150, deadline=None)
@given(st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in model.JOINT_LIMITS]))
def test_property_every_configuration_is_one_of_its_pose_branches(q):
    q = np.array(q)
    pose = dh.dh_tool_pose(q)
    sol = ik_analytic.solve_pose(pose)
    assert sol.ok
    for qs in sol.solutions:
        np.testing.assert_allclose(dh.dh_tool_pose(qs), pose, atol=1e-9)
    # On the base axis with a vertical approach, yaw and roll turn about one line and only
    # their sum is defined, so q itself need not be returned. Elsewhere it is; near the
    # stretched elbow (q3 ~ 0) acos keeps only half the digits: sqrt(eps) ~ 1e-8.
    if np.hypot(*pose[:2, 3]) > 1e-9 or np.hypot(*pose[:2, 2]) > 1e-9:
        assert np.min(np.abs(sol.solutions - q).max(axis=1)) < 1e-6


def test_on_the_base_axis_the_approach_fixes_the_arm_plane():
    # Put the tool point on the base axis with a tilted approach: with q2 = 0.5, q3 = -1
    # the wrist sits at u = L2 sin(0.5) - L3 sin(0.5) < 0 off the axis; a tool pitch phi
    # with Lt sin(phi) = -u brings the tool point back onto it.
    q2, q3 = 0.5, -1.0
    u = model.UPPER_ARM * np.sin(q2) + model.FOREARM * np.sin(q2 + q3)
    phi = np.arcsin(-u / model.WRIST_TO_TOOL)
    q = np.array([1.0, q2, q3, phi - q2 - q3, 0.3])
    pose = dh.dh_tool_pose(q)
    assert np.hypot(*pose[:2, 3]) < 1e-15
    sol = ik_analytic.solve_pose(pose)
    assert np.min(np.abs(sol.solutions - q).max(axis=1)) < 1e-9
    # the point-only entry assumes azimuth 0 there and cannot see the tilt's direction
    assert not np.any(np.all(np.abs(ik_analytic.solve(*ik_analytic.task_from_pose(pose)).solutions
                                    - q) < 1e-6, axis=1))


def _tipped_out_of_plane(pose, angle):
    """``pose`` turned by ``angle`` about the in-plane axis normal to its approach axis, so
    that the approach axis leaves the arm's plane by exactly ``angle``."""
    p, a = pose[:3, 3], pose[:3, 2]
    r_hat = np.array([p[0], p[1], 0.0]) / np.hypot(p[0], p[1])
    n = np.cross([0.0, 0.0, 1.0], r_hat)          # normal of the arm's plane
    b = np.cross(n, a)                            # in the plane, normal to a
    b /= np.linalg.norm(b)
    K = np.array([[0, -b[2], b[1]], [b[2], 0, -b[0]], [-b[1], b[0], 0]])
    turn = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K   # Rodrigues
    out = pose.copy()
    out[:3, :3] = turn @ pose[:3, :3]
    return out


def test_solve_pose_refuses_orientations_out_of_the_arms_plane():
    # 1000 poses the arm takes exactly (random joints), then tipped 0.2 rad out of the
    # plane: the approach axis is then 0.2 rad from every in-plane axis, so no 5-DOF
    # solution exists and the orientation error left is at least 0.2 rad.
    rng = np.random.default_rng(17)
    lo, hi = model.JOINT_LIMITS[:, 0], model.JOINT_LIMITS[:, 1]
    n_ok = n_tipped_ok = 0
    for _ in range(1000):
        pose = dh.dh_tool_pose(rng.uniform(lo, hi))
        if np.hypot(*pose[:2, 3]) < 1e-3:
            continue                              # on the axis the plane is not fixed by p
        exact = ik_analytic.solve_pose(pose)
        assert exact.ok and exact.orientation_error < 1e-12
        n_ok += 1
        tipped = ik_analytic.solve_pose(_tipped_out_of_plane(pose, 0.2))
        n_tipped_ok += tipped.ok
        assert tipped.orientation_error >= 0.2 - 1e-9
        assert "orientation out of reach" in tipped.reason
    assert n_ok > 990 and n_tipped_ok == 0
    # a tip inside the tolerance is round-off to the solver and still solved
    small = ik_analytic.solve_pose(_tipped_out_of_plane(pose, 0.5 * ik_analytic.ORIENTATION_TOL))
    assert small.ok and small.orientation_error == pytest.approx(0.5 * ik_analytic.ORIENTATION_TOL, rel=1e-3)
    loose = ik_analytic.solve_pose(_tipped_out_of_plane(pose, 0.2), tol=0.3)
    assert loose.ok and 0.2 - 1e-9 <= loose.orientation_error < 0.3
