"""The tracker's radius-bias calibration on filmed tosses of known path.

Height comes from the ball's pixel radius, Z = f R / r, so a bias of 0.15 px in r at
r ≈ 15 px is a 1 % error in Z, about 10 mm at the camera's distance, and it makes every
predicted catch late. Motion blur makes such a bias: the faded ends of the streak fall
below the colour threshold differently from a still ball's rim. The report verified
heights with a free-fall test and proposed a side camera; here balls are dropped and
thrown across the workspace along paths known exactly (:func:`eyehand.juggle.flight.simulate`,
the world's drag model; on the bench, the side camera's track), filmed at the overhead
camera's rate and exposure, and :func:`eyehand.juggle.tracker.calibrate_radius_bias` fits
r_true = s r + o to the frames.
"""

from __future__ import annotations

import numpy as np

from eyehand.juggle.config import BallConfig
from eyehand.juggle.flight import simulate
from eyehand.juggle.tracker import TrackerConfig, calibrate_radius_bias

# (p0, v0): drops from rest, and throws like the pattern's from either cup in either plane
TOSSES = (((-0.2, 0.0, 0.55), (0.0, 0.0, 0.0)), ((0.2, 0.05, 0.55), (0.0, 0.0, 0.0)),
          ((0.29, 0.045, -0.06), (-0.75, 0.0, 3.2)), ((0.29, -0.045, -0.06), (-0.75, 0.0, 3.2)),
          ((-0.29, 0.045, -0.06), (0.75, 0.0, 3.2)), ((-0.29, -0.045, -0.06), (0.75, 0.0, 3.2)))


def toss_frames(renderer, ball: BallConfig, *, exposure: float, fps: float = 30.0, tosses=TOSSES,
                phases: int = 3):
    """Frames of ``tosses`` [(p0, v0)] and the balls' true image radii (px) at mid-exposure.
    Each toss is filmed ``phases`` times with the shutter shifted by 1/(fps·phases)."""
    frames, radii = [], []
    for p0, v0 in tosses:
        tr = simulate(p0, v0, 0.9, ball, method="rk4", dt=1e-3)
        for k in range(phases):
            for t in np.arange(exposure + k / (fps * phases), tr.t[-1], 1.0 / fps):
                i1 = round(t / 1e-3)
                i0, im = i1 - round(exposure / 1e-3), i1 - round(exposure / 2e-3)
                if tr.p[i1, 2] < -0.1:
                    break
                _, r = renderer.image_disc(tr.p[[im]])
                frames.append(renderer.render([tr.p[[i0, i1]]]))
                radii.append(float(r[0]))
    return frames, radii


def calibrated_tracker(renderer, ball: BallConfig, *, exposure: float, cfg: TrackerConfig | None = None,
                       clutter=None) -> TrackerConfig:
    """``cfg`` with its radius bias fitted on filmed tosses (:func:`toss_frames`);
    ``clutter`` the scene's :func:`~eyehand.juggle.tracker.clutter_mask`."""
    frames, radii = toss_frames(renderer, ball, exposure=exposure)
    return calibrate_radius_bias(frames, radii, cfg, clutter=clutter)
