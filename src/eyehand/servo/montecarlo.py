"""Many servo runs from random starts: convergence rate and failures by cause.

A start is the goal camera displaced by a random translation (uniform in a ball of
``max_translation``) and a random rotation (uniform axis, angle uniform up to
``max_rotation``), redrawn until the whole tile is inside the image.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field, replace

import numpy as np

from eyehand.servo.pose import square_corners
from eyehand.servo.se3 import inv_pose, pose_from_translation_theta_u, theta_u_from_matrix
from eyehand.servo.sim import ServoConfig, default_camera, run_servo
from eyehand.servo.visibility import check_visibility


def random_start(rng, cd_T_o, side: float, camera=None, max_translation: float = 0.3,
                 max_rotation: float = math.radians(60.0), margin: float = 0.0, max_draws: int = 10000):
    """A random ``c_T_o`` with the whole tile in view, and how many draws it took.

    The camera is displaced from the goal pose by ``c*_T_c`` with translation uniform in
    the ball of radius ``max_translation`` (m) and rotation of angle uniform in
    ``[0, max_rotation]`` (rad) about a uniform axis.
    """
    camera = camera or default_camera()
    corners = square_corners(side)
    for draws in range(1, max_draws + 1):
        d = rng.normal(size=3)
        t = d / np.linalg.norm(d) * max_translation * rng.uniform() ** (1.0 / 3.0)
        a = rng.normal(size=3)
        tu = a / np.linalg.norm(a) * rng.uniform(0.0, max_rotation)
        c_T_o = inv_pose(pose_from_translation_theta_u(t, tu)) @ cd_T_o
        c_P = corners @ c_T_o[:3, :3].T + c_T_o[:3, 3]
        if (c_P[:, 2] > 0).all() and check_visibility(camera.project(c_P), c_P[:, 2], camera.width,
                                                       camera.height, margin).ok:
            return c_T_o, draws
    raise RuntimeError(f"no start with the tile in view in {max_draws} draws")


def failure_cause(stop_reason: str) -> str:
    """A short category for a stop reason."""
    # "not detected" first: its message also says "left the view"
    for key, cause in (("not detected", "tile not detected"), ("left the", "features left the image"),
                       ("behind", "behind the camera"), ("retreating", "retreat"), ("stalled", "stall"),
                       ("max-iter", "max-iter")):
        if key in stop_reason:
            return cause
    return stop_reason or "unknown"


@dataclass(frozen=True)
class CampaignResult:
    """Summary of one law over all starts."""

    label: str
    runs: int
    converged: int
    failures: dict
    iterations_median: float
    iterations_max: int
    final_error_max_converged: float
    config: ServoConfig
    failed_starts: list = field(default_factory=list)
    #: Largest rotation (rad) between a converged run's final pose and the goal pose: a run
    #: that matched the features with the corners misnamed would end 90° or 180° away.
    rotation_to_goal_max_converged: float = math.nan

    @property
    def rate(self) -> float:
        return self.converged / self.runs if self.runs else 0.0

    def to_dict(self) -> dict:
        return {
            "label": self.label, "runs": self.runs, "converged": self.converged, "rate": self.rate,
            "failures": dict(self.failures), "iterations_median": self.iterations_median,
            "iterations_max": self.iterations_max,
            "final_error_max_converged": self.final_error_max_converged,
            "rotation_to_goal_max_converged": self.rotation_to_goal_max_converged,
            "config": self.config.to_dict(), "failed_starts": self.failed_starts,
        }


def run_campaign(starts, cd_T_o, config: ServoConfig, label: str = "", progress=None) -> CampaignResult:
    """Run ``config`` from every start in ``starts`` (a list of ``c_T_o``)."""
    config = replace(config, record=False)
    conv, iters, errs, turns, causes, failed = 0, [], [], [], Counter(), []
    for i, c_T_o in enumerate(starts):
        r = run_servo(c_T_o, cd_T_o, config)
        if r.converged:
            conv += 1
            iters.append(r.iterations)
            errs.append(r.final_error)
            turn = np.asarray(cd_T_o)[:3, :3] @ np.asarray(r.c_T_o_final)[:3, :3].T
            turns.append(float(np.linalg.norm(theta_u_from_matrix(turn))))
        else:
            causes[failure_cause(r.stop_reason)] += 1
            failed.append({"index": i, "stop_reason": r.stop_reason, "c_T_o": np.asarray(c_T_o).tolist()})
        if progress is not None:
            progress(i)
    return CampaignResult(
        label=label or config.law, runs=len(starts), converged=conv, failures=dict(causes),
        iterations_median=float(np.median(iters)) if iters else math.nan,
        iterations_max=int(max(iters)) if iters else 0,
        final_error_max_converged=float(max(errs)) if errs else math.nan,
        config=config, failed_starts=failed,
        rotation_to_goal_max_converged=float(max(turns)) if turns else math.nan,
    )
