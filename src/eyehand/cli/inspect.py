"""The ``inspect`` command: photos of tiled walls to per-tile crack reports.

Also reachable as ``python -m eyehand.inspect``.

Exit codes of ``inspect run``: 0 done, 1 cracks found with ``--fail-on-crack``,
2 usage error, 3 some inputs failed (all others still processed and reported), 4 no tile
grid found in some photos (``no_grid``: nothing decided for them; others as usual).
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from pathlib import Path

from eyehand import __version__
from eyehand.cli._run import run_command
from eyehand.cli import inspect_eval

EXIT_OK, EXIT_CRACKS, EXIT_USAGE, EXIT_INPUT_FAILED, EXIT_NO_GRID = 0, 1, 2, 3, 4


def sample_paths() -> list[str]:
    """The wall photos bundled with eyehand."""
    folder = resources.files("eyehand.inspect") / "samples"
    return sorted(str(p) for p in folder.iterdir() if p.name.endswith(".jpg"))


def next_run_dir(out: Path, name: str, exist_ok: bool) -> Path:
    """``out/name``, or ``out/name2``, ``out/name3``... if it exists (YOLO-style)."""
    candidate = out / name
    if exist_ok or not candidate.exists():
        return candidate
    k = 2
    while (out / f"{name}{k}").exists():
        k += 1
    return out / f"{name}{k}"


def _positive_mm(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}")
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return v


def _cmd_run(args) -> int:
    from tqdm import tqdm

    from eyehand.inspect.batch import collect_inputs, run_batch, unique_stems
    from eyehand.inspect.pipeline import InspectConfig
    from eyehand.inspect.report import build_report, write_html, write_json, write_tiles_csv

    specs = list(args.paths)
    if args.sample:
        specs += sample_paths()
    if not specs:
        print("inspect run: give image files, globs or directories (or --sample)", file=sys.stderr)
        return EXIT_USAGE
    if args.reference:
        from eyehand.vision.io import ImageError, load_image

        try:
            load_image(args.reference)
        except ImageError as exc:
            print(f"inspect run: --reference {exc}", file=sys.stderr)
            return EXIT_USAGE
    try:
        config = InspectConfig(layout=args.layout, tile_size_mm=tuple(args.tile_size_mm) if args.tile_size_mm else None,
                               reference=args.reference, detector=args.detector)
    except ValueError as exc:
        print(f"inspect run: {exc}", file=sys.stderr)
        return EXIT_USAGE
    paths, problems = collect_inputs(specs)
    run_dir = next_run_dir(Path(args.out), args.name, args.exist_ok)
    run_dir.mkdir(parents=True, exist_ok=True)
    stems = unique_stems(paths)
    entries = []
    jsonl = open(run_dir / "results.jsonl", "w")
    failed = no_grid = 0

    def record(entry: dict):
        nonlocal failed, no_grid
        entries.append(entry)
        jsonl.write(json.dumps(entry) + "\n")
        jsonl.flush()
        if entry["status"] == "no_grid":
            no_grid += 1
            print(f"inspect: {entry['path']}: {entry['layout_note']}", file=sys.stderr)
        elif entry["status"] != "ok":
            failed += 1
            print(f"inspect: {entry['path']}: {entry['error']}", file=sys.stderr)

    for spec, reason in problems:
        record({"path": spec, "status": "error", "error": reason, "grid": None, "tiles": []})
    bar = tqdm(total=len(paths), unit="img", file=sys.stderr, disable=len(paths) <= 1 or args.quiet, desc="inspect")
    interrupted = False
    try:
        for entry in run_batch(paths, config, run_dir, stems, workers=args.workers):
            record(entry)
            bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        jsonl.close()
    order = {p: k for k, p in enumerate(list(dict.fromkeys([s for s, _ in problems] + paths)))}
    entries.sort(key=lambda e: order.get(e["path"], len(order)))
    doc = build_report(entries, config.to_dict())
    write_json(run_dir / "report.json", doc)
    write_tiles_csv(run_dir / "tiles.csv", entries)
    write_html(run_dir / "report.html", doc, stems, self_contained=args.self_contained)
    s = doc["summary"]
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        for e in entries:
            if e["status"] == "ok":
                rep = [f"{t['row']},{t['col']}" for t in e["tiles"] if t["decision"] == "replace"]
                grid = e["grid"]
                print(f"{e['path']}: {e['layout']} {grid['rows']}x{grid['cols']}, {len(e['tiles'])} tiles, "
                      f"{len(rep)} to replace" + (f" ({' '.join(rep)})" if rep else ""))
        print(f"{s['images']} images ({s['failed']} failed, {s['no_grid']} with no tile grid), {s['tiles']} tiles, "
              f"{s['replace']} to replace")
        print(f"results: {run_dir}/report.html  (report.json, tiles.csv, annotated/, masks/)")
    if interrupted:
        print(f"inspect: interrupted; {len(entries)} finished images are in {run_dir}", file=sys.stderr)
        return 130
    if failed:
        return EXIT_INPUT_FAILED
    if no_grid:
        return EXIT_NO_GRID
    if args.fail_on_crack and s["replace"] > 0:
        return EXIT_CRACKS
    return EXIT_OK


def _cmd_synth(args) -> int:
    import cv2

    from eyehand.datasets.synthetic import generate_wall

    out = Path(args.out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    (out / "masks").mkdir(parents=True, exist_ok=True)
    (out / "truth").mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    names = []
    for k in tqdm(range(args.n), unit="wall", file=sys.stderr, disable=args.n <= 1, desc="synth"):
        seed = args.seed + k
        wall = generate_wall(seed)
        stem = f"wall_{seed:06d}"
        (out / "images" / f"{stem}.jpg").write_bytes(wall.jpeg_bytes)
        cv2.imwrite(str(out / "masks" / f"{stem}.png"), wall.crack_mask.astype("uint8") * 255)
        (out / "truth" / f"{stem}.json").write_text(json.dumps(wall.to_dict()))
        names.append(stem)
    if args.json:
        print(json.dumps({"out": str(out), "walls": names}))
    else:
        print(f"{len(names)} walls in {out}/images (masks/, truth/ beside)")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="inspect", description="Tile-wall crack inspection.")
    parser.add_argument("--version", action="version", version=f"eyehand {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="{run,eval,synth}")
    sub.required = True

    run = sub.add_parser("run", help="inspect wall photos and write a per-tile crack report")
    run.add_argument("paths", nargs="*", help="image files, globs or directories")
    run.add_argument("--sample", action="store_true", help="also inspect the wall photos bundled with eyehand")
    run.add_argument("--out", default="runs/inspect", help="parent folder of runs (default runs/inspect)")
    run.add_argument("--name", default="exp", help="run folder name; exp, exp2, exp3, ... (default exp)")
    run.add_argument("--exist-ok", action="store_true", help="reuse --name's folder instead of numbering a new one")
    run.add_argument("--json", action="store_true", help="print report.json to stdout")
    run.add_argument("--layout", choices=("auto", "wall", "single"), default="auto",
                     help="wall: find the tile grid (error if none); single: the whole image is one tile; "
                          "auto (default): the grid when one is found")
    run.add_argument("--tile-size-mm", nargs=2, type=_positive_mm, default=None, metavar=("W", "H"),
                     help="tile face size for mm measurements (W along the rows; turned if the photo shows it "
                          "the other way). Without it, mm are against an assumed 100 mm side, marked mm_assumed, "
                          "and lengths are also given in tile sides")
    run.add_argument("--reference", help="photo of a known-good tile for MSE/PSNR (default: the median tile)")
    run.add_argument("--detector", choices=("classical", "learned"), default="classical")
    run.add_argument("--fail-on-crack", action="store_true", help="exit 1 when any tile is to be replaced")
    run.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--self-contained", action="store_true",
                     help="embed the thumbnails in report.html (data: URIs), so it shows them on its own")
    run.set_defaults(func=_cmd_run)

    synth = sub.add_parser("synth", help="write seeded synthetic wall photos with ground truth")
    synth.add_argument("--out", required=True)
    synth.add_argument("--n", type=int, default=10)
    synth.add_argument("--seed", type=int, default=0)
    synth.add_argument("--json", action="store_true")
    synth.set_defaults(func=_cmd_synth)

    inspect_eval.add_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "workers", 1) < 1:
        parser.error("--workers must be at least 1")
    return run_command(args, "inspect")


if __name__ == "__main__":
    sys.exit(main())
