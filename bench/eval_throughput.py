"""Eval throughput of ``inspect eval`` on one dataset with each engine, and the speedups.

    python bench/eval_throughput.py [--dataset ../shared/datasets/masonry_dais]
                                    [--detector learned] [--split all]

Each configuration runs ``python -m eyehand.inspect eval`` in a fresh output folder (no
resumption) and reads images/second from its summary.json (wall time of the evaluation
loop, process start-up and cluster start-up included for Dask). Peers side by side:
``--workers 1`` (in-process), ``--workers 2`` (process pool), ``--engine dask --workers 2``
(a dask.distributed LocalCluster started by the command, start-up included) and
``--engine dask --scheduler ADDRESS`` (a LocalCluster of 2 single-threaded workers started
beforehand, so its start-up is excluded).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONFIGS = {
    "local --workers 1": ["--workers", "1"],
    "local --workers 2": ["--workers", "2"],
    "dask --workers 2 (LocalCluster)": ["--engine", "dask", "--workers", "2"],
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--dataset", type=Path, default=Path("../shared/datasets/masonry_dais"))
    parser.add_argument("--detector", default="learned")
    parser.add_argument("--split", default="all")
    args = parser.parse_args()
    from distributed import LocalCluster

    rows = {}
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
    configs = {**CONFIGS, "dask --scheduler (running cluster, 2 workers)":
               ["--engine", "dask", "--scheduler", cluster.scheduler_address]}
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, extra) in enumerate(configs.items()):
            out = Path(tmp) / str(i)
            cmd = [sys.executable, "-m", "eyehand.inspect", "eval", str(args.dataset),
                   "--detector", args.detector, "--split", args.split, "--out", str(out),
                   "--no-gallery", "--json", *extra]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            total = time.perf_counter() - t0
            summary = json.loads((out / "summary.json").read_text())
            t = summary["timing"]
            rows[name] = {"images": summary["n_images"], "images_per_second":
                          t["images_per_second"], "eval_wall_s": t["wall_seconds"],
                          "process_wall_s": total,
                          "detector_ms_per_image": 1000 * t["detector_seconds_per_image"],
                          "ods_f1": summary["pixel"]["ods_f1"]}
    cluster.close()
    base = rows["local --workers 1"]["images_per_second"]
    for name, r in rows.items():
        print(f"{name:46s} {r['images_per_second']:7.1f} img/s  speedup "
              f"{r['images_per_second'] / base:4.2f}  (eval {r['eval_wall_s']:.1f} s, "
              f"process {r['process_wall_s']:.1f} s, ODS F1 {r['ods_f1']:.4f})")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
