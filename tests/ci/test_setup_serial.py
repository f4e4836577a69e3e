""".ci/setup-serial.sh leaves the machine alone: run against stub apt-get, dpkg-query and
id commands (nothing real is installed), it installs only what is missing, refuses an
install that would upgrade an installed package, and skips where apt is absent."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / ".ci" / "setup-serial.sh"
BASH = shutil.which("bash")
pytestmark = pytest.mark.skipif(BASH is None, reason="needs bash")


def _stub(folder: Path, name: str, body: str) -> None:
    p = folder / name
    p.write_text("#!" + BASH + "\n" + body + "\n")
    p.chmod(0o755)


def _run(tmp_path: Path, installed: set[str], simulate: str = "", with_apt: bool = True):
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    for tool in ("awk", "tr", "tail", "cat", "printf"):
        if shutil.which(tool):
            os.symlink(shutil.which(tool), bin_ / tool)
    log = tmp_path / "apt.log"
    _stub(bin_, "id", "echo 0")  # root: no sudo involved
    _stub(bin_, "npm", "exit 0")
    if with_apt:
        cases = " ".join(sorted(installed)) or "none"
        _stub(bin_, "dpkg-query", f'for p in {cases}; do [ "$p" = "${{@: -1}}" ] && '
                                  f'{{ printf "install ok installed"; exit 0; }}; done; exit 1')
        _stub(bin_, "apt-get", f'echo "$*" >> {log}\n'
                               f'case "$*" in *" -s "*|"install -s"*) printf "%s\\n" "{simulate}";; esac')
    proc = subprocess.run([BASH, str(SCRIPT)], env={"PATH": str(bin_)}, capture_output=True, text=True,
                          timeout=60)
    calls = log.read_text().splitlines() if log.exists() else []
    return proc, calls


ALL = {"simavr", "libsimavr2", "libsimavr-dev", "libsimavrparts1", "libelf-dev", "gcc", "libc6-dev"}


def test_nothing_to_do_when_all_present(tmp_path):
    proc, calls = _run(tmp_path, ALL)
    assert proc.returncode == 0 and "all present" in proc.stderr and calls == []


def test_installs_only_the_missing_without_upgrades(tmp_path):
    proc, calls = _run(tmp_path, ALL - {"simavr"}, simulate="Inst simavr (1.6 Debian:12/stable [amd64])")
    assert proc.returncode == 0, proc.stderr
    install = [c for c in calls if c.startswith("install -y")]
    assert len(install) == 1 and install[0].split()[-1] == "simavr" and "--no-upgrade" in install[0]


def test_refuses_an_install_that_would_upgrade_glibc(tmp_path):
    plan = "Inst libc6 [2.36-9] (2.36-9+deb12u4 Debian:12/stable [amd64])"
    proc, calls = _run(tmp_path, ALL - {"libc6-dev"}, simulate=plan)
    assert proc.returncode == 0 and "would upgrade" in proc.stderr and "libc6" in proc.stderr
    assert not [c for c in calls if c.startswith("install -y")]


def test_skips_where_apt_is_absent(tmp_path):
    proc, calls = _run(tmp_path, set(), with_apt=False)
    assert proc.returncode == 0 and "no apt here" in proc.stderr
