"""tools/fetch_real_walls.py against a tiny bare git mirror made here (no network)."""

import hashlib
import importlib.util
import json
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="git is needed to build the mirror")


def _tool():
    spec = importlib.util.spec_from_file_location("fetch_real_walls", ROOT / "tools" / "fetch_real_walls.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _git(*args, cwd):
    env = {"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t", "PATH": "/usr/bin:/bin:/usr/local/bin", "HOME": str(cwd)}
    return subprocess.run(["git", *args], cwd=cwd, env=env, check=True, capture_output=True, text=True).stdout.strip()


@pytest.fixture
def bench(tmp_path):
    """A mirror holding owner/walls with one photo, and a manifest + truth naming it."""
    work = tmp_path / "work"
    (work / "pics").mkdir(parents=True)
    photo = bytes(range(256)) * 4
    (work / "pics" / "wall one.jpg").write_bytes(photo)
    _git("init", "-q", cwd=work)
    _git("add", ".", cwd=work)
    _git("commit", "-qm", "photo", cwd=work)
    commit = _git("rev-parse", "HEAD", cwd=work)
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    _git("clone", "-q", "--bare", str(work), str(mirror / "owner+walls" / "repo"), cwd=tmp_path)
    man_dir = tmp_path / "real_walls"
    (man_dir / "truth").mkdir(parents=True)
    (man_dir / "truth" / "walls_one.json").write_text(json.dumps({"blocks": [], "tags": ["no_tiles"]}))
    entry = {"stem": "walls_one", "file": "walls_one.jpg", "repo": "owner/walls", "commit": commit,
             "path": "pics/wall one.jpg", "sha256": hashlib.sha256(photo).hexdigest()}
    (man_dir / "manifest.json").write_text(json.dumps({"photos": [entry]}))
    return {"mirror": mirror, "manifest": man_dir / "manifest.json", "photo": photo, "entry": entry}


def test_mirror_fetch_writes_image_and_truth(bench, tmp_path):
    out = tmp_path / "out"
    rc = _tool().main(["--out", str(out), "--mirror", str(bench["mirror"]), "--manifest", str(bench["manifest"])])
    assert rc == 0
    assert (out / "images" / "walls_one.jpg").read_bytes() == bench["photo"]
    assert json.loads((out / "truth" / "walls_one.json").read_text())["tags"] == ["no_tiles"]


def test_wrong_sha256_fails_with_one_line(bench, tmp_path, capsys):
    man = json.loads(bench["manifest"].read_text())
    man["photos"][0]["sha256"] = "0" * 64
    bench["manifest"].write_text(json.dumps(man))
    out = tmp_path / "out"
    rc = _tool().main(["--out", str(out), "--mirror", str(bench["mirror"]), "--manifest", str(bench["manifest"])])
    assert rc == 3
    err = [line for line in capsys.readouterr().err.splitlines() if "walls_one" in line]
    assert len(err) == 1 and "sha256" in err[0]
    assert not (out / "images" / "walls_one.jpg").exists()


def test_missing_mirror_repo_fails(bench, tmp_path, capsys):
    shutil.rmtree(bench["mirror"] / "owner+walls")
    rc = _tool().main(["--out", str(tmp_path / "out"), "--mirror", str(bench["mirror"]), "--manifest", str(bench["manifest"])])
    assert rc == 3
    assert "no mirror of owner/walls" in capsys.readouterr().err


def test_list_prints_repo_commit_path_sha(bench, capsys):
    assert _tool().main(["--list", "--manifest", str(bench["manifest"])]) == 0
    e = bench["entry"]
    assert capsys.readouterr().out.strip() == f"{e['repo']}@{e['commit']}:{e['path']} {e['sha256']}"


def test_out_is_required_without_list(bench):
    with pytest.raises(SystemExit) as exc:
        _tool().main(["--manifest", str(bench["manifest"])])
    assert exc.value.code == 2


def test_committed_manifest_matches_truth_files():
    # Every manifest entry has its annotation, named by stem and pointing at the entry's file.
    man = json.loads((ROOT / "bench" / "real_walls" / "manifest.json").read_text())["photos"]
    for e in man:
        truth = json.loads((ROOT / "bench" / "real_walls" / "truth" / f"{e['stem']}.json").read_text())
        assert truth["image"] == e["file"] and truth["source"]["commit"] == e["commit"]
        assert len(e["sha256"]) == 64 and len(e["commit"]) == 40


def test_mirror_may_be_a_checkout_with_dot_git(bench, tmp_path):
    # Snapshots arrive either as a bare git dir or as a checkout whose history is in .git.
    repo = bench["mirror"] / "owner+walls" / "repo"
    repo.rename(tmp_path / "bare")
    repo.mkdir()
    (tmp_path / "bare").rename(repo / ".git")
    out = tmp_path / "out"
    rc = _tool().main(["--out", str(out), "--mirror", str(bench["mirror"]), "--manifest", str(bench["manifest"])])
    assert rc == 0 and (out / "images" / "walls_one.jpg").read_bytes() == bench["photo"]
