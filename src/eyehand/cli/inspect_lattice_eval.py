"""``inspect eval FOLDER`` on a folder of annotated lattices (``FOLDER/truth/*.json``).

Runs ``inspect_path`` on every annotated photo with the usual inspect options and reports
lattice recall and precision (matched by geometry), cracked-tile recall, false ``replace``
among sound tiles and photos with a false lattice (docs/eval.md, "Lattice evaluation on
real photos").
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from eyehand.cli._run import positive_number

DEFAULT_DETECTOR = "classical"  # as in ``inspect run``
# The library's values, spelled here so that building the parser imports nothing heavy
# (tests/cli/test_grammar.py checks they match eyehand.inspect and eyehand.evaluate).
LAYOUTS = ("auto", "wall", "single")
MATCH_TOLERANCE = 0.2



def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options only a lattice folder uses (the ``eval`` parser holds the shared ones)."""
    g = p.add_argument_group("lattice folders (FOLDER/truth/*.json)")
    g.add_argument("--layout", choices=LAYOUTS, default="auto", help="inspect's --layout (default auto)")
    g.add_argument("--tile-size-mm", nargs=2, type=positive_number, default=None, metavar=("W", "H"),
                   help="inspect's tile face size for mm measurements (default: unknown, mm against an "
                        "assumed 100 mm side, as in inspect run)")
    g.add_argument("--match-tolerance", type=positive_number, default=MATCH_TOLERANCE,
                   help=f"a predicted tile matches a truth cell when all 4 corners are within this "
                        f"fraction of the cell's side (default {MATCH_TOLERANCE:g})")
    g.add_argument("--manifest", type=Path, default=None,
                   help="JSON with a split per stem for --split (default FOLDER/manifest.json if "
                        "present, else the stem hash of docs/splits.md)")


def _usage(message: str) -> int:
    print(f"inspect eval: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from eyehand.evaluate.lattice_report import build_summary, headline, write_gallery, write_index, write_summary
    from eyehand.evaluate.lattice_runner import LatticeDatasetError, load_lattice_dataset, run_lattice_eval
    from eyehand.inspect.pipeline import InspectConfig

    if args.workers < 1:
        return _usage(f"--workers must be >= 1, got {args.workers}")
    if args.limit is not None and args.limit < 1:
        return _usage(f"--limit must be >= 1, got {args.limit}")
    if args.engine != "local" or args.scheduler:
        return _usage(f"{args.dataset_dir}: --engine dask and --scheduler are for images/ + masks/ folders")
    if not args.match_tolerance < 0.5:
        return _usage(f"--match-tolerance must be below 0.5 (half a cell), got {args.match_tolerance:g}")
    try:
        config = InspectConfig(layout=args.layout, tile_size_mm=args.tile_size_mm and tuple(args.tile_size_mm),
                               detector=args.detector or DEFAULT_DETECTOR)
        dataset = load_lattice_dataset(args.dataset_dir, split=args.split, manifest=args.manifest)
    except (LatticeDatasetError, ValueError) as exc:
        return _usage(str(exc))
    if not dataset.photos:
        return _usage("; ".join(f"{f}: {p}" for f, p in dataset.problems[:3]))
    out = args.out or Path("runs") / "eval" / Path(dataset.root).name
    n_total = min(len(dataset.photos), args.limit or len(dataset.photos))
    rows, resumed = [], 0
    t0 = time.perf_counter()
    try:
        stream = run_lattice_eval(dataset, config, out, workers=args.workers, limit=args.limit,
                                  tolerance=args.match_tolerance)
        with tqdm(total=n_total, file=sys.stderr, unit="photo", desc=Path(dataset.root).name) as bar:
            for row, was_resumed in stream:
                rows.append(row)
                resumed += was_resumed
                bar.update(1)
    except OSError as exc:
        return _usage(f"{out}: {exc}")
    wall = time.perf_counter() - t0
    engine = {"workers": args.workers, "computed": len(rows) - resumed, "resumed": resumed, "wall_seconds": wall}
    summary = build_summary(rows, dataset, config.to_dict(), tolerance=args.match_tolerance, engine=engine)
    write_summary(summary, out)
    gallery = None if args.no_gallery else write_gallery(rows, dataset, out)
    index = write_index(summary, out, gallery)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"{Path(dataset.root).name} ({dataset.split}), {config.detector} detector, layout {config.layout}:")
        for k, v in headline(summary):
            print(f"  {k}: {v}")
        for f, p in dataset.problems:
            print(f"  skipped {f}: {p}")
        for x in summary["not_scored"]:
            print(f"  not scored {x['stem']}: {x['problem']}")
        print(f"  report: {index}")
    return 0 if summary["n_evaluated"] else 2
