"""Cost per image of `inspect run --engine dask` against the local pool, in one run.

    python bench/inspect_dask.py [--n 8] [--workers 2]

Each engine runs the whole command (``eyehand.cli.inspect.main``, outputs written) on
``n`` and on ``2n`` synthetic 1024x768 walls. The difference of the two wall times over
``n`` is the cost of one more image, start-up excluded; what is left of the ``n``-image
time is the fixed cost (pool spawn or cluster start, reports). Engines: local with 1
worker, local with ``--workers`` processes, and Dask with a LocalCluster of ``--workers``
processes started by the command itself (the same path as ``--scheduler ADDR``, plus the
cluster's start-up).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def make_walls(folder: Path, n: int) -> None:
    from eyehand.datasets.synthetic import generate_wall

    photos = [generate_wall(80 + k, image_size=(1024, 768), crack_probability=0.3).jpeg_bytes for k in range(3)]
    folder.mkdir(parents=True)
    for k in range(n):
        (folder / f"w{k:03d}.jpg").write_bytes(photos[k % 3])


def wall_seconds(argv: list[str]) -> float:
    from eyehand.cli.inspect import main

    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):  # the per-image lines; the table is ours
        code = main(argv)
    if code != 0:
        raise SystemExit(f"inspect {' '.join(argv)} exited {code}")
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8, help="images in the short run; the long one has twice as many")
    parser.add_argument("--workers", type=int, default=2, help="processes of the pool and of the cluster")
    parser.add_argument("--repeat", type=int, default=2, help="runs per point; the fastest counts (default 2)")
    args = parser.parse_args(argv)
    engines = [("local, 1 worker", ["--workers", "1"]),
               (f"local, {args.workers} workers", ["--workers", str(args.workers)]),
               (f"dask LocalCluster, {args.workers} workers", ["--engine", "dask", "--workers", str(args.workers)])]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for n in (args.n, 2 * args.n):
            make_walls(tmp / f"in{n}", n)
        # warm-up: this process imports the inspection path once, outside the timings
        wall_seconds(["run", str(tmp / f"in{args.n}" / "w000.jpg"), "--out", str(tmp / "warm"), "--quiet"])
        for label, extra in engines:
            runs = iter(range(10 ** 6))
            # min of --repeat runs: the machine's other load only ever adds time
            t = {n: min(wall_seconds(["run", str(tmp / f"in{n}"), "--out", str(tmp / f"{label}{n}_{next(runs)}"),
                                      "--quiet", *extra]) for _ in range(args.repeat))
                 for n in (args.n, 2 * args.n)}
            per_image = (t[2 * args.n] - t[args.n]) / args.n
            rows.append((label, t[args.n], t[2 * args.n], per_image, t[args.n] - args.n * per_image))
    print(f"| engine | {args.n} images (s) | {2 * args.n} images (s) | per image (s) | fixed (s) |")
    print("|---|---:|---:|---:|---:|")
    for label, a, b, per, fixed in rows:
        print(f"| {label} | {a:.2f} | {b:.2f} | {per:.3f} | {fixed:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
