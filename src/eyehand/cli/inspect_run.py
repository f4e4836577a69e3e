"""``inspect run``: photos to a run folder, kept consistent through Ctrl-C and resumable.

The run folder holds ``run.json`` (the inputs and the configuration, written before the
first image), ``results.jsonl`` (one line per finished image, appended), ``report.json``
(rewritten atomically after every image, with ``interrupted``, ``total`` and ``done``),
and at the end ``tiles.csv``, ``report.html``, ``annotated/`` and ``masks/``.
``--resume`` reads run.json and results.jsonl and inspects only what is missing.

Exit codes (docs/cli.md): 0 done, 1 cracks found with --fail-on-crack, 2 usage error
(nothing is written), 3 some inputs failed, 4 some photos show no tile grid, 13 and 14:
3 or 4 with cracks found under --fail-on-crack, 130 interrupted.
"""

from __future__ import annotations

import json
import os
import sys
import time
from contextlib import closing
from importlib import resources
from pathlib import Path

from eyehand.cli._run import positive_number, usage_error, whole_count

EXIT_OK, EXIT_CRACKS, EXIT_USAGE, EXIT_INPUT_FAILED, EXIT_NO_GRID, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130
CRACKS_TOO = 10  # added to 3 or 4 when --fail-on-crack also found cracks
RUN_SCHEMA_VERSION = 1
DEFAULT_ROOT = Path("runs") / "inspect"
WORKER_FAILED = "worker failed"  # the error of an image whose worker died (eyehand.inspect.batch)


class UsageError(Exception):
    """Bad input found before anything is written."""


def sample_paths() -> list[str]:
    """The wall photos bundled with eyehand."""
    folder = resources.files("eyehand.inspect") / "samples"
    return sorted(str(p) for p in folder.iterdir() if p.name.endswith(".jpg"))


def next_run_dir(root: Path, name: str = "exp") -> Path:
    """``root/name``, or ``root/name2``, ``root/name3``... if it exists (YOLO-style)."""
    candidate = root / name
    if not candidate.exists():
        return candidate
    k = 2
    while (root / f"{name}{k}").exists():
        k += 1
    return root / f"{name}{k}"


def latest_run_dir(root: Path = DEFAULT_ROOT) -> Path | None:
    """The most recently written run folder under ``root`` (the default of ``--resume``)."""
    runs = [p for p in root.glob("*") if (p / "run.json").is_file()] if root.is_dir() else []
    return max(runs, key=lambda p: (p / "run.json").stat().st_mtime, default=None)


def _check_out_dir(out: Path, exist_ok: bool) -> None:
    """Refuse an --out that is a file, sits under a file, or already holds a run."""
    for p in (out, *out.parents):
        if p.exists() and not p.is_dir():
            raise UsageError(f"--out {out}: {p} is a file, not a folder")
    if (out / "results.jsonl").exists() and not exist_ok:
        raise UsageError(f"--out {out}: already holds a run; --resume to carry it on, "
                         "--exist-ok to start it over")


def _plan_new(args) -> dict:
    """Inputs, configuration and run folder of a new run; raises UsageError."""
    from eyehand.inspect.batch import collect_inputs, unique_stems
    from eyehand.inspect.pipeline import InspectConfig

    specs = list(args.paths) + (sample_paths() if args.sample else [])
    if not specs:
        raise UsageError("give image files, globs or directories (or --sample)")
    if args.reference:
        from eyehand.vision.io import ImageError, load_image

        try:
            load_image(args.reference)
        except ImageError as exc:
            raise UsageError(f"--reference {exc}") from None
    try:
        config = InspectConfig(layout=args.layout,
                               tile_size_mm=tuple(args.tile_size_mm) if args.tile_size_mm else None,
                               reference=args.reference, detector=args.detector)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    paths, problems = collect_inputs(specs)
    if not paths:
        for spec, reason in problems:
            print(f"inspect: {spec}: {reason}", file=sys.stderr)
        raise UsageError("nothing to inspect: no input names an image")
    out = Path(args.out) if args.out else next_run_dir(DEFAULT_ROOT)
    _check_out_dir(out, args.exist_ok)
    return {"schema_version": RUN_SCHEMA_VERSION, "paths": paths, "problems": problems,
            "stems": unique_stems(paths), "config": config.to_dict(), "out": out}


def _plan_resume(args) -> dict:
    """Reload a run folder's plan from its run.json; raises UsageError."""
    if args.paths or args.sample:
        raise UsageError("--resume carries on a run with its own inputs; give no paths or --sample")
    folder = args.resume or args.out or latest_run_dir()
    if not folder:
        raise UsageError(f"--resume: no run folder under {DEFAULT_ROOT}; name one")
    out = Path(folder)
    try:
        plan = json.loads((out / "run.json").read_text())
    except (OSError, ValueError) as exc:
        raise UsageError(f"--resume {out}: not a run folder ({exc})") from None
    if plan.get("schema_version") != RUN_SCHEMA_VERSION:
        raise UsageError(f"--resume {out}: run.json schema {plan.get('schema_version')}, "
                         f"this eyehand writes {RUN_SCHEMA_VERSION}")
    plan["problems"] = [tuple(p) for p in plan["problems"]]
    plan["out"] = out
    return plan


def read_finished(jsonl: Path) -> list[dict]:
    """The entries of results.jsonl; a last line cut off by a kill is dropped (and cut
    from the file, so appending continues on a clean line)."""
    if not jsonl.exists():
        return []
    data = jsonl.read_bytes()
    good = data[: data.rfind(b"\n") + 1]
    if len(good) != len(data):
        with open(jsonl, "r+b") as f:
            f.truncate(len(good))
    entries = []
    for line in good.splitlines():
        try:
            entries.append(json.loads(line))
        except ValueError:
            continue
    return entries


class RunFolder:
    """The files of one run, kept consistent after every finished image."""

    def __init__(self, plan: dict, resume: bool):
        from eyehand.inspect.pipeline import InspectConfig

        self.out = plan["out"]
        self.plan = plan
        self.config = InspectConfig(**plan["config"])
        self.order = {p: k for k, p in enumerate(dict.fromkeys([s for s, _ in plan["problems"]] + plan["paths"]))}
        self.out.mkdir(parents=True, exist_ok=True)
        jsonl = self.out / "results.jsonl"
        known = set(self.order)
        # A worker that died (killed with its process group, out of memory) is no verdict
        # on the image: resuming inspects it again.
        self.entries = [e for e in read_finished(jsonl) if e.get("path") in known
                        and not str(e.get("error") or "").startswith(WORKER_FAILED)] if resume else []
        self.entries = list({e["path"]: e for e in self.entries}.values())
        self.jsonl = open(jsonl, "a" if resume else "w")
        self.total = len(self.order)
        self._last_write_end = self._last_write_cost = 0.0
        self.write_report(interrupted=False)
        # Last: a folder with run.json always has a report.json that says how far it got.
        run_json = {k: v for k, v in plan.items() if k != "out"}
        _write_atomic(self.out / "run.json", json.dumps(run_json, indent=1))

    def done_paths(self) -> set[str]:
        return {e["path"] for e in self.entries}

    def record(self, entry: dict) -> None:
        """Append one finished image to results.jsonl and rewrite report.json.

        The rewrite grows with the run (the whole report each time): it is skipped while
        less than twice its own last duration has passed since, so on a long run it
        never takes more than about a third of the time. In a run of photos of ordinary
        size that is after every image; results.jsonl always is, and :meth:`finish`
        writes the report last in any case.
        """
        self.entries.append(entry)
        self.jsonl.write(json.dumps(entry) + "\n")
        self.jsonl.flush()
        if time.monotonic() - self._last_write_end >= 2 * self._last_write_cost:
            self.write_report(interrupted=False)

    def document(self, interrupted: bool) -> dict:
        from eyehand.inspect.report import build_report

        self.entries.sort(key=lambda e: self.order.get(e["path"], len(self.order)))
        doc = build_report(self.entries, self.config.to_dict())
        doc.update(interrupted=interrupted, total=self.total, done=len(self.entries))
        return doc

    def write_report(self, interrupted: bool) -> dict:
        start = time.monotonic()
        doc = self.document(interrupted)
        _write_atomic(self.out / "report.json", json.dumps(doc, indent=1))
        self._last_write_end = time.monotonic()
        self._last_write_cost = self._last_write_end - start
        return doc

    def finish(self, interrupted: bool, self_contained: bool = False) -> dict:
        from eyehand.inspect.report import write_html, write_tiles_csv

        self.jsonl.close()
        doc = self.write_report(interrupted)
        write_tiles_csv(self.out / "tiles.csv", self.entries)
        write_html(self.out / "report.html", doc, self.plan["stems"], self_contained=self_contained)
        return doc


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def cmd_run(args) -> int:
    if args.scheduler and args.engine != "dask":
        return usage_error(args, "--scheduler needs --engine dask")
    if args.engine == "dask":
        import distributed  # noqa: F401  (missing: the dask extra's message, before any folder)
    try:
        plan = _plan_resume(args) if args.resume is not None else _plan_new(args)
    except UsageError as exc:
        return usage_error(args, str(exc))
    from tqdm import tqdm

    from eyehand.inspect.batch import run_batch, write_outputs

    run = RunFolder(plan, resume=args.resume is not None)
    interrupted = False
    bar = None
    try:
        done = run.done_paths()
        for spec, reason in plan["problems"]:
            if spec not in done:
                print(f"inspect: {spec}: {reason}", file=sys.stderr)
                run.record({"path": spec, "status": "error", "error": reason, "grid": None, "tiles": []})
        todo = [p for p in plan["paths"] if p not in done]
        bar = tqdm(total=len(plan["paths"]), initial=len(plan["paths"]) - len(todo), unit="img",
                   file=sys.stderr, disable=len(todo) <= 1 or args.quiet, desc="inspect")
        with closing(run_batch(todo, run.config, workers=args.workers, engine=args.engine,
                               scheduler=args.scheduler)) as stream:
            for item in stream:
                write_outputs(run.out, plan["stems"][item.path], item)
                if item.entry["status"] == "no_grid":
                    print(f"inspect: {item.path}: {item.entry['layout_note']}", file=sys.stderr)
                elif item.entry["status"] != "ok":
                    print(f"inspect: {item.path}: {item.entry['error']}", file=sys.stderr)
                run.record(item.entry)
                bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    doc = run.finish(interrupted, self_contained=args.self_contained)
    _print_summary(args, doc, run.out)
    if interrupted:
        print(f"inspect: interrupted; {doc['done']} of {doc['total']} images are in {run.out} "
              f"(inspect run --resume {run.out} carries on)", file=sys.stderr)
        return EXIT_INTERRUPTED
    s = doc["summary"]
    return exit_code(s["failed"] > 0, s.get("no_grid", 0) > 0, args.fail_on_crack and s["replace"] > 0)


def exit_code(inputs_failed: bool, no_grid: bool, cracks_flagged: bool) -> int:
    """The exit code of a finished run (docs/cli.md): the worse input condition, 3 (an
    input failed) before 4 (a photo shows no tile grid), plus 10 when --fail-on-crack
    found cracks as well; 1 when cracks are all there is to say."""
    base = EXIT_INPUT_FAILED if inputs_failed else (EXIT_NO_GRID if no_grid else EXIT_OK)
    if not cracks_flagged:
        return base
    return EXIT_CRACKS if base == EXIT_OK else base + CRACKS_TOO


def _print_summary(args, doc: dict, out: Path) -> None:
    s = doc["summary"]
    if args.json:
        print(json.dumps(doc, indent=1))
        return
    for e in doc["images"]:
        if e["status"] == "ok":
            rep = [f"{t['row']},{t['col']}" for t in e["tiles"] if t["decision"] == "replace"]
            grid = e["grid"]
            print(f"{e['path']}: {e['layout']} {grid['rows']}x{grid['cols']}, {len(e['tiles'])} tiles, "
                  f"{len(rep)} to replace" + (f" ({' '.join(rep)})" if rep else ""))
    print(f"{s['images']} images ({s['failed']} failed, {s.get('no_grid', 0)} with no tile grid), "
          f"{s['tiles']} tiles, {s['replace']} to replace")
    print(f"results: {out}/report.html  (report.json, tiles.csv, annotated/, masks/)")




def add_command(sub) -> None:
    """Add ``run`` to the ``inspect`` sub-parsers."""
    run = sub.add_parser("run", help="inspect wall photos and write a per-tile crack report",
                         description="Inspect wall photos into one run folder (report.json, "
                         "results.jsonl, tiles.csv, report.html, annotated/, masks/).")
    run.add_argument("paths", nargs="*", help="image files, globs or directories")
    run.add_argument("--sample", action="store_true", help="also inspect the wall photos bundled with eyehand")
    run.add_argument("--out", default=None, metavar="DIR",
                     help=f"the run folder itself (default: a new {DEFAULT_ROOT}/exp, exp2, ...)")
    run.add_argument("--exist-ok", action="store_true",
                     help="start over in an --out that already holds a run")
    run.add_argument("--resume", nargs="?", const="", default=None, metavar="RUN_DIR",
                     help="carry on an interrupted run: RUN_DIR, else --out, else the latest "
                          f"run under {DEFAULT_ROOT}; finished images are not recomputed")
    run.add_argument("--json", action="store_true", help="print report.json to stdout")
    run.add_argument("--layout", choices=("auto", "wall", "single"), default="auto",
                     help="wall: find the tile grid (error if none); single: the whole image is one tile; "
                          "auto (default): the grid when one is found")
    run.add_argument("--tile-size-mm", nargs=2, type=positive_number, default=None, metavar=("W", "H"),
                     help="tile face size for mm measurements (W along the rows; turned if the photo shows it "
                          "the other way). Without it, mm are against an assumed 100 mm side, marked mm_assumed, "
                          "and lengths are also given in tile sides")
    run.add_argument("--reference", metavar="PHOTO",
                     help="photo of a known-good tile for MSE/PSNR (default: the median tile)")
    run.add_argument("--detector", choices=("classical", "learned"), default="classical",
                     help="crack detector (default classical; docs/cli.md says why)")
    run.add_argument("--fail-on-crack", action="store_true", help="exit 1 when any tile is to be replaced")
    run.add_argument("--workers", type=whole_count, default=1,
                     help="processes, or Dask workers of a LocalCluster (default 1)")
    run.add_argument("--engine", choices=("local", "dask"), default="local",
                     help="local: this machine; dask: a dask.distributed cluster (the dask extra)")
    run.add_argument("--scheduler", default=None, metavar="ADDR",
                     help="address of a running dask scheduler (tcp://host:8786) with --engine dask; "
                          "without it a LocalCluster of --workers is started")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--self-contained", action="store_true",
                     help="embed the thumbnails in report.html (data: URIs), so it shows them on its own")
    run.set_defaults(func=cmd_run)
