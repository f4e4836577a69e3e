"""Ctrl-C figures of `inspect run`: time to stop, images reported against images done.

    python bench/inspect_interrupt.py [--images 24] [--after 3] [--baseline REV]

For 1 and 2 workers: start a run on ``--images`` synthetic walls, wait until ``--after``
are in results.jsonl, send SIGINT to the whole process group (as a terminal's Ctrl-C
does), and measure the time until the process has exited. Then count what the folder
holds: images in report.json, lines in results.jsonl, annotated images written, and
whether stderr holds a traceback. ``--baseline REV`` runs the same on that revision's
src/ (its run folder is ``--out``/exp there), in the same run, for comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def make_walls(folder: Path, n: int) -> None:
    from eyehand.datasets.synthetic import generate_wall

    photos = [generate_wall(70 + k, image_size=(1024, 768), crack_probability=0.3).jpeg_bytes for k in range(3)]
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(n):
        (folder / f"w{k:03d}.jpg").write_bytes(photos[k % 3])


def default_sigint() -> None:
    # A shell starts background jobs with SIGINT ignored, and the child would inherit it.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def lines(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


def interrupt(src: Path, walls: Path, out: Path, workers: int, after: int, baseline: bool) -> dict:
    argv = [sys.executable, "-m", "eyehand.cli.inspect", "run", str(walls), "--workers", str(workers), "--quiet"]
    argv += ["--out", str(out.parent), "--name", out.name] if baseline else ["--out", str(out)]
    proc = subprocess.Popen(argv, env={**os.environ, "PYTHONPATH": str(src)}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=default_sigint)
    while lines(out / "results.jsonl") < after and proc.poll() is None:
        time.sleep(0.01)
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate()
    stop_s = time.monotonic() - t0
    try:
        report = json.loads((out / "report.json").read_text())
        reported = len(report["images"])
    except (OSError, ValueError):
        report, reported = {}, None
    annotated = len(list((out / "annotated").glob("*.jpg"))) if (out / "annotated").exists() else 0
    return {"workers": workers, "exit": proc.returncode, "stop_s": stop_s, "reported": reported,
            "jsonl": lines(out / "results.jsonl"), "annotated": annotated,
            "interrupted_flag": report.get("interrupted"), "traceback": "Traceback" in err}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=24, help="walls in the run (default 24)")
    parser.add_argument("--after", type=int, default=3, help="interrupt once this many are done (default 3)")
    parser.add_argument("--baseline", default=None, metavar="REV", help="also run this git revision's src/")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        make_walls(tmp / "walls", args.images)
        trees = [("this branch", ROOT / "src", False)]
        if args.baseline:
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline, "src"],
                                     capture_output=True, check=True).stdout
            (tmp / "base").mkdir()
            subprocess.run(["tar", "-x", "-C", str(tmp / "base")], input=archive, check=True)
            trees.append((args.baseline, tmp / "base" / "src", True))
        for label, src, baseline in trees:
            for workers in (1, 2):
                out = tmp / f"{label.replace(' ', '_')}_{workers}" / "exp"
                rows.append({"code": label, **interrupt(src, tmp / "walls", out, workers, args.after, baseline)})
    print(f"{args.images} images of 1024x768, SIGINT to the process group once {args.after} are done")
    print("| code | workers | exit | time to stop (s) | in report.json | in results.jsonl | annotated | "
          "`interrupted` | traceback |")
    print("|---|---:|---:|---:|---:|---:|---:|---|---|")
    for r in rows:
        print(f"| {r['code']} | {r['workers']} | {r['exit']} | {r['stop_s']:.2f} | {r['reported']} | {r['jsonl']} | "
              f"{r['annotated']} | {r['interrupted_flag']} | {'yes' if r['traceback'] else 'no'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
