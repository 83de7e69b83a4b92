#!/usr/bin/env bash
# CI agreement check: our solver vs OpenSees on 20 random parameter sets of the Luo 2021 model.
#   1. bench/setup.sh    installs libblas3/liblapack3, openseespy and numpy (idempotent)
#   2. cargo build       release build of our CLI (default target dir, or $CARGO_TARGET_DIR if set)
#   3. the check         bench/opensees_compare.py --check --points 20 (exit 1 on any disagreement)
set -euo pipefail
cd "$(dirname "$0")/.."

bash bench/setup.sh
cargo build --release -p follicle-model
target_dir="${CARGO_TARGET_DIR:-target}"
bin="$target_dir/release/follicle"
[ -x "$bin" ] || { echo "bench/ci_check.sh: ERROR: $bin not found after the build" >&2; exit 1; }
python3 bench/opensees_compare.py --check --points 20 --binary "$bin"
