#!/usr/bin/env bash
# CI set-up for the headless-browser test of report.html (tests/inspect/test_report_browser.py):
# Debian's chromium, driven by Playwright from pip with executable_path=/usr/bin/chromium
# (Playwright's own browser download is never used). Installs chromium only when it is
# missing and never upgrades a package already installed; where apt-get (or root/sudo) is
# absent, or the install fails, it says so and carries on: the browser test then skips.
set -uo pipefail
if [ -x /usr/bin/chromium ]; then
  echo "setup-browser: /usr/bin/chromium present, nothing to install"
  exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "setup-browser: apt-get not found; skipping (the browser test will skip)"
  exit 0
fi
if [ "$(id -u)" -eq 0 ]; then SUDO=
elif command -v sudo >/dev/null; then SUDO=sudo
else
  echo "setup-browser: not root and no sudo; skipping (the browser test will skip)"
  exit 0
fi
export DEBIAN_FRONTEND=noninteractive
install="apt-get install -y --no-install-recommends --no-upgrade chromium"
if ! $SUDO apt-get update; then
  echo "setup-browser: apt-get update failed; skipping (the browser test will skip)"
  exit 0
fi
# --no-upgrade only guards the packages named; a dependency could still pull a newer
# version of something installed (libc). Simulate first: apt marks an upgrade by the
# installed version in brackets ("Inst libc6 [2.36-9] (2.36-10 ...)").
upgrades=$($SUDO $install -s | grep '^Inst [^ ]* \[' || true)
if [ -n "$upgrades" ]; then
  echo "setup-browser: installing chromium would upgrade system packages; skipping:"
  echo "$upgrades"
  exit 0
fi
if ! $SUDO $install; then
  echo "setup-browser: installing chromium failed; skipping (the browser test will skip)"
fi
exit 0
