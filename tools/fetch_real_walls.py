"""Fetch the real-photo benchmark: the photos from their public repositories, our annotations.

    PYTHONPATH=src python tools/fetch_real_walls.py --out DIR [--mirror /work/.mirror] [--list]

Reads ``bench/real_walls/manifest.json`` (one entry per photo: stem, file, repo, commit, path,
sha256, ...) and writes ``DIR/images/<file>`` and ``DIR/truth/<stem>.json``. Each photo comes
from a local mirror of its repository when ``--mirror`` is given (``MIRROR/<owner>+<name>/repo``,
a bare git directory, or a checkout holding ``.git``, read with ``git show COMMIT:PATH``), else from
``https://raw.githubusercontent.com/<repo>/<commit>/<path>``. Every photo's bytes must match the
manifest's sha256. ``--list`` prints ``repo@commit:path sha256`` lines and fetches nothing.

Exit 0 when every photo arrived, 3 when any failed (one line each on stderr), 2 on a usage
error.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = ROOT / "bench" / "real_walls" / "manifest.json"
RAW_URL = "https://raw.githubusercontent.com/{repo}/{commit}/{path}"
KEYS = ("stem", "file", "repo", "commit", "path", "sha256")


class FetchError(Exception):
    """One photo could not be had; the message says which and why."""


def load_manifest(path: Path) -> list[dict]:
    try:
        entries = json.loads(path.read_text(encoding="utf-8"))["photos"]
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise SystemExit(f"fetch_real_walls: {path}: cannot read manifest ({exc})") from None
    for k, e in enumerate(entries):
        missing = [key for key in KEYS if key not in e]
        if missing:
            raise SystemExit(f"fetch_real_walls: {path}: entry {k} lacks {', '.join(missing)}")
    return entries


def from_mirror(mirror: Path, entry: dict) -> bytes:
    base = mirror / entry["repo"].replace("/", "+", 1) / "repo"
    # A snapshot is either a bare git directory or a checkout with .git inside it.
    git_dir = next((d for d in (base, base / ".git") if (d / "objects").is_dir()), None)
    if git_dir is None:
        raise FetchError(f"no mirror of {entry['repo']} at {base}")
    if shutil.which("git") is None:
        raise FetchError("git is not installed, needed to read the mirror")
    res = subprocess.run(["git", f"--git-dir={git_dir}", "show", f"{entry['commit']}:{entry['path']}"],
                         capture_output=True)
    if res.returncode != 0:
        why = res.stderr.decode("utf-8", "replace").strip().splitlines()
        raise FetchError(f"git show failed in {git_dir}: {why[-1] if why else 'no message'}")
    return res.stdout


def from_web(entry: dict, timeout: float = 30.0) -> bytes:
    url = RAW_URL.format(**{k: entry[k] for k in ("repo", "commit")},
                         path=urllib.request.quote(entry["path"]))
    try:
        with urllib.request.urlopen(url, timeout=timeout) as resp:
            return resp.read()
    except (urllib.error.URLError, OSError) as exc:
        raise FetchError(f"download of {url} failed ({exc})") from None


def fetch_one(entry: dict, out: Path, mirror: Path | None, truth_dir: Path) -> None:
    data = from_mirror(mirror, entry) if mirror else from_web(entry)
    digest = hashlib.sha256(data).hexdigest()
    if digest != entry["sha256"]:
        raise FetchError(f"sha256 {digest[:12]}... does not match the manifest's {entry['sha256'][:12]}...")
    truth = truth_dir / f"{entry['stem']}.json"
    if not truth.is_file():
        raise FetchError(f"no annotation {truth}")
    (out / "images" / entry["file"]).write_bytes(data)
    shutil.copyfile(truth, out / "truth" / truth.name)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--out", type=Path, help="folder to write images/ and truth/ into")
    ap.add_argument("--mirror", type=Path, help="folder of bare git mirrors <owner>+<name>/repo; default: download")
    ap.add_argument("--manifest", type=Path, default=MANIFEST, help="manifest.json to read (default: the benchmark's)")
    ap.add_argument("--list", action="store_true", help="print repo@commit:path sha256 per photo and fetch nothing")
    args = ap.parse_args(argv)
    entries = load_manifest(args.manifest)
    if args.list:
        for e in entries:
            print(f"{e['repo']}@{e['commit']}:{e['path']} {e['sha256']}")
        return 0
    if args.out is None:
        ap.error("--out is required unless --list is given")
    if args.mirror is not None and not args.mirror.is_dir():
        ap.error(f"--mirror {args.mirror}: no such folder")
    truth_dir = args.manifest.parent / "truth"
    for sub in ("images", "truth"):
        (args.out / sub).mkdir(parents=True, exist_ok=True)
    failed = 0
    for e in entries:
        try:
            fetch_one(e, args.out, args.mirror, truth_dir)
        except FetchError as exc:
            print(f"fetch_real_walls: {e['stem']} ({e['repo']}:{e['path']}): {exc}", file=sys.stderr)
            failed += 1
    print(f"fetch_real_walls: {len(entries) - failed} of {len(entries)} photos in {args.out}", file=sys.stderr)
    return 3 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
