"""Plots of a servo run: feature paths in the image, error norm, camera path in 3-D."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_servo_result(result, out_dir, width: int = 640, height: int = 480) -> list[Path]:
    """Write ``features.png``, ``error.png`` and ``camera_path.png`` into ``out_dir``.

    Parameters
    ----------
    result : ServoResult
        A run with its trajectory recorded.
    out_dir : path
        Created if missing.

    Returns
    -------
    list of the written paths.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    steps = result.trajectory
    if not steps:
        raise ValueError("the result has no recorded trajectory to plot")
    uv = np.array([s.uv for s in steps])  # (K, 4, 2)
    err = np.array([s.error for s in steps])
    pos = np.array([s.o_t_c for s in steps])
    star = np.array(result.uv_star)
    paths = []

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for i in range(uv.shape[1]):
        ax.plot(uv[:, i, 0], uv[:, i, 1], "-", lw=1)
    ax.plot(*np.vstack([uv[0], uv[0][:1]]).T, "o--", color="k", mfc="w", label="start")
    ax.plot(*np.vstack([star, star[:1]]).T, "*:", color="k", label="goal")
    ax.set_xlim(-0.5, width - 0.5)
    ax.set_ylim(height - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title("feature paths in the image")
    ax.legend(loc="best")
    paths.append(out / "features.png")
    fig.savefig(paths[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.semilogy(np.arange(len(err)), np.maximum(err, 1e-300))
    ax.axhline(result.config.tol, color="k", ls=":", label="tol")
    ax.set_xlabel("iteration")
    ax.set_ylabel("squared task error")
    ax.set_title(f"{result.config.law.upper()} error ({result.stop_reason})")
    ax.legend()
    paths.append(out / "error.png")
    fig.savefig(paths[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)

    fig = plt.figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], "b-", label="camera centre")
    ax.plot(*pos[0], "ko", mfc="w", label="start")
    ax.plot(*pos[-1], "k*", label="end")
    h = 0.5 * result.config.side
    sq = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0], [-h, -h, 0]])
    ax.plot(sq[:, 0], sq[:, 1], sq[:, 2], "r-", label="tile")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("camera path in the tile frame")
    ax.legend(loc="upper left")
    paths.append(out / "camera_path.png")
    fig.savefig(paths[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)
    return paths
