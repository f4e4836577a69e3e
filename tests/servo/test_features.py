import numpy as np
import pytest

from eyehand.servo.features import estimate_interaction, features_from_points, interaction_matrix, point_features
from eyehand.servo.se3 import exp_twist, inv_pose
from eyehand.vision.camera import PinholeCamera


def test_point_interaction_matrix_closed_form():
    # Chaumette & Hutchinson 2006 eq. (11) for x = 0.1, y = -0.2, Z = 2, by hand.
    L = interaction_matrix(np.array([0.1, -0.2]), 2.0)
    expected = [[-0.5, 0, 0.05, -0.02, -1.01, -0.2], [0, -0.5, -0.1, 1.04, 0.02, -0.1]]
    np.testing.assert_allclose(L, expected, atol=1e-15)


def test_interaction_matrix_predicts_feature_motion():
    # ṡ = L v for a camera moving with twist v in its own frame past fixed points.
    rng = np.random.default_rng(4)
    c_P = np.column_stack([rng.uniform(-0.2, 0.2, (5, 2)), rng.uniform(0.5, 1.5, 5)])
    s, Z = features_from_points(c_P)
    L = interaction_matrix(s, Z)
    assert L.shape == (10, 6)
    for _ in range(5):
        v = rng.normal(size=6)
        h = 1e-7
        c2_T_c = inv_pose(exp_twist(v * h))
        s2, _ = features_from_points(c_P @ c2_T_c[:3, :3].T + c2_T_c[:3, 3])
        np.testing.assert_allclose((s2 - s) / h, L @ v, rtol=1e-5, atol=1e-5)


def test_estimates():
    s, s_star = np.array([0.1, 0.2, -0.1, 0.3]), np.array([0.0, 0.1, -0.2, 0.2])
    Lc, Ld = interaction_matrix(s, [1.0, 2.0]), interaction_matrix(s_star, 0.5)
    np.testing.assert_array_equal(estimate_interaction("current", s, [1.0, 2.0], s_star, 0.5), Lc)
    np.testing.assert_array_equal(estimate_interaction("desired", s, [1.0, 2.0], s_star, 0.5), Ld)
    np.testing.assert_allclose(estimate_interaction("mean", s, [1.0, 2.0], s_star, 0.5), (Lc + Ld) / 2)
    with pytest.raises(ValueError, match="interaction"):
        estimate_interaction("median", s, 1.0, s_star, 1.0)


def test_point_features_from_pixels_through_intrinsics():
    cam = PinholeCamera(500.0, 400.0, 320.0, 240.0, 640, 480)
    s = point_features(cam, [[320.0, 240.0], [820.0, 640.0]])
    np.testing.assert_allclose(s, [0, 0, 1.0, 1.0])
    with pytest.raises(ValueError, match="uv"):
        point_features(cam, [1.0, 2.0, 3.0])
