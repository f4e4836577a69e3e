"""Same scenarios, eyehand vs Corke's machinevision-toolbox-python: iteration counts and
first velocities where the laws coincide. Writes reports/servo/mvtb_comparison.md.

    pip install machinevision-toolbox-python   # the peer, for this comparison only
    python bench/servo_vs_mvtb.py

Where the laws coincide:
- IBVS with the current interaction matrix and true depths. The toolbox servos pixel
  coordinates with the pixel Jacobian and a per-step gain; with square pixels
  (fx = fy = f) ``(f L)⁺ (f e) = L⁺ e``, so its ``lmbda`` is our λ·dt and its pixel
  ``eterm`` is ``f·sqrt(tol)`` for our ``‖e‖² < tol``.
- PBVS on c*_T_c: the toolbox moves the camera by ``interp1(λ)`` of ``c_T_c*``: the
  translation λ·t and the rotation λ·θ about the same axis, which is our twist
  ``(−λ Rᵀ c*t_c, −λ θu)`` times dt. Its stop test is ``‖Td.delta()‖ < eterm`` with
  ``Td.delta() ≈ λ·e``, so ``eterm = λ·dt·sqrt(tol)``.
Integration differs: the toolbox applies ``SE3.Delta(v)`` (first order) for IBVS and the
split translation/rotation of ``interp1`` for PBVS, where we apply the SE(3) exponential of
the twist. The first displacement is therefore compared on what both apply exactly
(translation for IBVS, translation and rotation for PBVS); iteration counts may differ by
the integrators' second-order terms. Both count the steps taken before the error is below
the tolerance; the toolbox also appends the step on which it notices, so its history is
one longer and we subtract that one.
"""

from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path

import numpy as np

from eyehand.servo.pose import square_corners
from eyehand.servo.se3 import inv_pose, pose_from_translation_theta_u, theta_u_from_matrix
from eyehand.servo.sim import ServoConfig, run_servo
from eyehand.vision.camera import PinholeCamera

OUT = Path(__file__).resolve().parent.parent / "reports" / "servo" / "mvtb_comparison.md"
CAM = PinholeCamera(800.0, 800.0, 500.0, 500.0, 1000, 1000)  # CentralCamera.Default()
SIDE = 0.5
LAM, DT, TOL = 1.6, 0.05, 1e-6  # toolbox lmbda = 0.08 per step, its IBVS default
SCENARIOS = {
    "shift": ([0.3, -0.2, 2.0], [0, 0, 0]),
    "shift+depth": ([0.4, 0.3, 3.0], [0, 0, 0]),
    "roll 30°": ([0.1, 0.1, 2.0], [0, 0, 30]),
    "tilt+roll": ([0.2, -0.1, 2.5], [8, -8, 25]),
    "Corke's example": ([0.6, -0.4, 3.5], [5, 10, 34]),
}
GOAL = pose_from_translation_theta_u([0, 0, 1.5], [0, 0, 0])


def ours(law, c_T_o):
    r = run_servo(c_T_o, GOAL, ServoConfig(law=law, side=SIDE, gain=LAM, dt=DT, tol=TOL, max_iter=2000), CAM)
    return r.iterations, np.array(r.first_velocity) * DT, r.converged


def toolbox(law, c_T_o):
    from machinevisiontoolbox import IBVS, PBVS, CentralCamera
    from spatialmath import SE3

    P = square_corners(SIDE).T
    cam = CentralCamera.Default()
    pose_0 = SE3(inv_pose(c_T_o), check=False)
    if law == "ibvs":
        vs = IBVS(cam, P=P, pose_0=pose_0, pose_d=SE3(inv_pose(GOAL), check=False), graphics=False,
                  lmbda=LAM * DT, eterm=800.0 * math.sqrt(TOL))
    else:
        vs = PBVS(cam, P=P, pose_0=pose_0, pose_d=SE3(GOAL, check=False), graphics=False,
                  lmbda=LAM * DT, eterm=LAM * DT * math.sqrt(TOL))
    with contextlib.redirect_stdout(io.StringIO()):  # the toolbox prints its outcome
        vs.run(2000)
    first = np.linalg.inv(np.asarray(pose_0.A)) @ np.asarray(vs.history[0].pose.A)
    disp = np.concatenate([first[:3, 3], theta_u_from_matrix(first[:3, :3])])
    return len(vs.history) - 1, disp, np.array(vs.history[0].vel)


def main() -> None:
    try:
        import machinevisiontoolbox  # noqa: F401
    except ImportError:
        print("machinevision-toolbox-python is not installed: pip install machinevision-toolbox-python")
        return
    lines = [
        "# eyehand vs machinevision-toolbox-python (Corke), where the laws coincide",
        "",
        "Regenerate: `pip install machinevision-toolbox-python && python bench/servo_vs_mvtb.py`.",
        "Camera: the toolbox's default (f = 800 px, 1000×1000); 0.5 m square; goal fronto-parallel at",
        f"1.5 m; λ = {LAM}/s, dt = {DT} s (toolbox lmbda = {LAM * DT:g}); tolerance ‖e‖² < {TOL:g}.",
        "First displacement = first twist × dt (toolbox: pose change of its first step).",
        "",
        "| law | scenario (start c_T_o: m, θu °) | iterations eyehand | iterations toolbox | "
        "first displacement max abs diff |",
        "|---|---|---|---|---|",
    ]
    for law in ("ibvs", "pbvs"):
        for name, (t, tu) in SCENARIOS.items():
            c_T_o = pose_from_translation_theta_u(t, np.radians(tu))
            n_ours, d_ours, ok = ours(law, c_T_o)
            n_tb, d_tb, vel_tb = toolbox(law, c_T_o)
            # IBVS: the toolbox's rotation is trnorm(I + [ω]×), not exp([ω]×): compare its
            # translation, which it applies exactly, and its ω from history (delta of Delta).
            if law == "ibvs":
                diff = np.abs(d_ours[:3] - d_tb[:3]).max()
                rot = np.abs(d_ours[3:] - vel_tb[3:]).max()
                note = f"{diff:.1e} (translation); ω {rot:.1e}"
            else:
                note = f"{np.abs(d_ours - d_tb).max():.1e}"
            lines.append(f"| {law.upper()} | {name} ({', '.join(f'{v:g}' for v in t)}; "
                         f"{', '.join(f'{v:g}' for v in tu)}) | {n_ours}{'' if ok else ' (not converged)'} | "
                         f"{n_tb} | {note} |")
    text = "\n".join(lines) + "\n"
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
