import math

import numpy as np

from eyehand.servo.montecarlo import failure_cause, random_start, run_campaign
from eyehand.servo.pose import square_corners
from eyehand.servo.se3 import inv_pose, pose_from_translation_theta_u, theta_u_from_matrix
from eyehand.servo.sim import ServoConfig, default_camera

GOAL = pose_from_translation_theta_u([0, 0, 0.5], [0, 0, 0])


def test_random_starts_respect_the_bounds_and_show_the_tile():
    rng = np.random.default_rng(10)
    cam = default_camera()
    for _ in range(50):
        c_T_o, draws = random_start(rng, GOAL, 0.1, max_translation=0.3, max_rotation=math.radians(60))
        cd_T_c = GOAL @ inv_pose(c_T_o)
        assert np.linalg.norm(cd_T_c[:3, 3]) <= 0.3 + 1e-12
        assert np.linalg.norm(theta_u_from_matrix(cd_T_c[:3, :3])) <= math.radians(60) + 1e-12
        uv = cam.project(square_corners(0.1) @ c_T_o[:3, :3].T + c_T_o[:3, 3])
        assert np.all((uv >= -0.5) & (uv <= [639.5, 479.5])) and draws >= 1


def test_small_campaign_and_causes():
    rng = np.random.default_rng(11)
    starts = [random_start(rng, GOAL, 0.1)[0] for _ in range(10)]
    r = run_campaign(starts, GOAL, ServoConfig(law="ibvs"))
    assert r.runs == 10 and r.converged == 10 and r.to_dict()["rate"] == 1.0
    # a margin larger than half the image makes every start fail on visibility
    bad = run_campaign(starts[:2], GOAL, ServoConfig(margin=300.0))
    assert bad.converged == 0 and bad.failures == {"features left the image": 2}
    assert failure_cause("stopped: reached max-iter 5") == "max-iter"
    assert failure_cause("stopped: tile not detected in the rendered image (left the view or too small)") \
        == "tile not detected"
