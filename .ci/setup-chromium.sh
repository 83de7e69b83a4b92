#!/usr/bin/env bash
# Idempotent install of Debian's `chromium`, which the explorer's browser test drives headless
# (tests/tests/it/explorer_browser.rs). Non-interactive, as root; skipped when already present.
set -euo pipefail
if command -v chromium >/dev/null 2>&1; then
    exit 0
fi
die() { echo ".ci/setup-chromium.sh: ERROR: $*" >&2; exit 1; }
command -v apt-get >/dev/null || die "apt-get not found; install chromium by hand"
[ "$(id -u)" -eq 0 ] || die "installing chromium needs root"
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y --no-install-recommends chromium </dev/null; then
    apt-get update </dev/null || die "apt-get update failed"
    apt-get install -y --no-install-recommends chromium </dev/null || die "apt-get install chromium failed"
fi
command -v chromium >/dev/null || die "chromium is not on PATH after the install"
