"""Accuracy of `inspect` on generated walls, against their exact ground truth.

    python tools/eval_synthetic.py                 # 200 walls, both renderers -> reports/inspect/
    python tools/eval_synthetic.py --n 20 --style flat

Seeds start at 10000: the detector was tuned on seeds below 1000 only. Per wall it matches
every fully visible true tile to the detected tile with the nearest centre and records the
corner error, the replace decision, and for cracked tiles caught the crack length (relative)
and max-width errors (in image pixels of that tile).
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from eyehand.inspect import InspectConfig, inspect_image

REPORTS = Path(__file__).resolve().parents[1] / "reports" / "inspect"
FIRST_SEED = 10000


def _generator(style: str):
    if style == "flat":
        from eyehand.datasets.synthetic import generate_wall

        return generate_wall
    from eyehand.datasets.walls_3d import generate_wall_3d

    return generate_wall_3d


def evaluate_wall(args) -> dict:
    style, seed = args
    wall = _generator(style)(seed)
    res = inspect_image(wall.image, InspectConfig(tile_size_mm=wall.tile_size_mm))
    out = {"seed": seed, "tilt_deg": wall.tilt_deg, "texture": wall.texture, "dark_grout": wall.dark_grout,
           "layout": res.layout, "fully_visible": 0, "found": 0, "corner_err": [], "decisions": [],
           "length_rel_err": [], "max_width_err_px": [], "mean_width_err_px": []}
    full = [t for t in wall.tiles if t.fully_visible]
    out["fully_visible"] = len(full)
    if res.status != "ok" or res.layout != "wall" or not res.tiles:
        out["decisions"] = [[t.cracked, None] for t in full]
        return out
    centres = np.array([t.corners.mean(axis=0) for t in res.tiles])
    for gt in full:
        k = int(np.argmin(np.linalg.norm(centres - gt.corners.mean(axis=0), axis=1)))
        det = res.tiles[k]
        err = np.linalg.norm(det.corners - gt.corners, axis=1)
        if err.max() > 5.0:  # no detected tile there
            out["decisions"].append([gt.cracked, None])
            continue
        out["found"] += 1
        out["corner_err"].extend(err.tolist())
        pred = det.decision == "replace"
        out["decisions"].append([gt.cracked, pred])
        if gt.cracked and pred:
            c = gt.crack
            out["length_rel_err"].append(abs(det.crack.length_mm - c.length_mm) / c.length_mm)
            out["max_width_err_px"].append(abs(det.crack.max_width_mm - c.max_width_mm) * gt.px_per_mm)
            out["mean_width_err_px"].append(abs(det.crack.mean_width_mm - c.mean_width_mm) * gt.px_per_mm)
    return out


def summarise(rows: list[dict]) -> dict:
    cat = lambda k: np.array([v for r in rows for v in r[k]], float)
    dec = [d for r in rows for d in r["decisions"]]
    correct = sum(1 for t, p in dec if p is not None and bool(p) == bool(t))
    cracked = [d for d in dec if d[0]]
    return {
        "walls": len(rows),
        "fully_visible_tiles": int(sum(r["fully_visible"] for r in rows)),
        "tiles_found_pct": 100.0 * sum(r["found"] for r in rows) / max(1, sum(r["fully_visible"] for r in rows)),
        "median_corner_error_px": float(np.median(cat("corner_err"))) if len(cat("corner_err")) else None,
        "p95_corner_error_px": float(np.percentile(cat("corner_err"), 95)) if len(cat("corner_err")) else None,
        "decisions_correct_pct": 100.0 * correct / max(1, len(dec)),
        "cracked_tiles": len(cracked),
        "cracked_tiles_caught_pct": 100.0 * sum(1 for t, p in cracked if p) / max(1, len(cracked)),
        "false_replace": sum(1 for t, p in dec if p and not t),
        "median_length_error_pct": 100.0 * float(np.median(cat("length_rel_err"))),
        "median_max_width_error_px": float(np.median(cat("max_width_err_px"))),
        "median_mean_width_error_px": float(np.median(cat("mean_width_err_px"))),
        "walls_without_grid": [r["seed"] for r in rows if r["layout"] != "wall"],
    }


TARGETS = [
    ("tiles_found_pct", ">=", 99.0, "fully visible tiles found (%)"),
    ("median_corner_error_px", "<=", 1.5, "median corner error (px)"),
    ("decisions_correct_pct", ">=", 98.0, "replace decisions correct (%)"),
    ("median_length_error_pct", "<=", 10.0, "median crack length error (%)"),
    ("median_max_width_error_px", "<=", 0.5, "median max-width error (px)"),
]


def markdown(results: dict) -> str:
    lines = ["# `inspect` accuracy on generated walls", "",
             "Regenerate: `python tools/eval_synthetic.py` (seeds from 10000; tuning used seeds < 1000).", "",
             "| measure | target | " + " | ".join(results) + " |", "|---|---|" + "---|" * len(results)]
    for key, op, target, label in TARGETS:
        cells = []
        for s in results.values():
            v = s[key]
            ok = v is not None and (v >= target if op == ">=" else v <= target)
            cells.append(f"{v:.3f} {'✓' if ok else '✗'}" if v is not None else "—")
        lines.append(f"| {label} | {op} {target:g} | " + " | ".join(cells) + " |")
    for extra in ("walls", "fully_visible_tiles", "cracked_tiles", "cracked_tiles_caught_pct", "false_replace",
                  "p95_corner_error_px", "median_mean_width_error_px"):
        lines.append(f"| {extra.replace('_', ' ')} | | " + " | ".join(
            f"{s[extra]:.3f}" if isinstance(s[extra], float) else str(s[extra]) for s in results.values()) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--style", choices=("flat", "3d", "both"), default="both")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    styles = ["flat", "3d"] if args.style == "both" else [args.style]
    results = {}
    from tqdm import tqdm

    for style in styles:
        jobs = [(style, FIRST_SEED + k) for k in range(args.n)]
        with ProcessPoolExecutor(args.workers) as pool:
            rows = list(tqdm(pool.map(evaluate_wall, jobs), total=len(jobs), file=sys.stderr, desc=style))
        results[{"flat": "flat texture (synthetic.py)", "3d": "3-D scene (walls_3d.py)"}[style]] = summarise(rows)
    REPORTS.mkdir(parents=True, exist_ok=True)
    (REPORTS / "synthetic.json").write_text(json.dumps(results, indent=1))
    (REPORTS / "synthetic.md").write_text(markdown(results))
    print(markdown(results))


if __name__ == "__main__":
    main()
