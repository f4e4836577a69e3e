#!/usr/bin/env bash
# CI set-up for the headless-browser test of report.html (tests/inspect/test_report_browser.py):
# Debian's chromium, driven by Playwright from pip with executable_path=/usr/bin/chromium
# (Playwright's own browser download is never used). Installs chromium only when it is
# missing, never upgrades anything already on the system, and skips where apt-get is absent;
# without chromium the test skips with a reason.
set -euo pipefail
if [ -x /usr/bin/chromium ]; then
  echo "setup-browser: /usr/bin/chromium present, nothing to install"
  exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "setup-browser: apt-get not found; skipping (the browser test will skip)"
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
# --no-upgrade: install chromium and what it lacks, never a newer version of a package
# already installed (the system's libc and friends stay as they are).
$SUDO apt-get install -y --no-install-recommends --no-upgrade chromium
