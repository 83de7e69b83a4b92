#!/usr/bin/env bash
# Builds the `follicle` CLI for the checks (bench/ci_check.sh, python/ci.sh) and prints its path.
#   FEM_CHECK_PROFILE=release (default)  `cargo build --release -p follicle-model`
#   FEM_CHECK_PROFILE=dev (.ci/run)      the binary `cargo test --workspace` builds: a no-op right
#       after the tests, with their features (`cargo build -p follicle-model` would recompile
#       some 60 crates with other features); the same arithmetic, and no second, optimised
#       build of the workspace (that build was 13 of CI's 45 minutes)
set -euo pipefail
cd "$(dirname "$0")/.."
profile="${FEM_CHECK_PROFILE:-release}"
case "$profile" in
    release) cargo build --release -p follicle-model >&2; out_dir=release ;;
    dev) cargo test --workspace --no-run >&2; out_dir=debug ;;
    *) echo "bench/cli_binary.sh: ERROR: FEM_CHECK_PROFILE=$profile; use release or dev" >&2; exit 1 ;;
esac
bin="$(realpath -m "${CARGO_TARGET_DIR:-target}")/$out_dir/follicle"
[ -x "$bin" ] || { echo "bench/cli_binary.sh: ERROR: $bin not found after the build" >&2; exit 1; }
echo "$bin"
