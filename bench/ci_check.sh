#!/usr/bin/env bash
# CI agreement check: our solver vs OpenSees on 20 random parameter sets of the Luo 2021 model.
#   1. bench/setup.sh    installs libblas3/liblapack3, openseespy and numpy (idempotent)
#   2. cargo build       release build of our CLI (default target dir, or $CARGO_TARGET_DIR if set);
#                        with FEM_CHECK_PROFILE=dev (as .ci/run sets it) the debug build instead, which
#                        `cargo test --workspace` has just made: the same arithmetic, no second
#                        optimised build of the workspace (that build was 13 of CI's 45 minutes)
#   3. the check         bench/opensees_compare.py --check --points 20 (exit 1 on any disagreement)
set -euo pipefail
cd "$(dirname "$0")/.."

bash bench/setup.sh
profile="${FEM_CHECK_PROFILE:-release}"
case "$profile" in
    release) out_dir=release ;;
    dev) out_dir=debug ;;
    *) echo "bench/ci_check.sh: ERROR: FEM_CHECK_PROFILE=$profile; use release or dev" >&2; exit 1 ;;
esac
if [ "$profile" = dev ]; then
    # The binary `cargo test --workspace` builds, with that command's features: a no-op after it
    # (`cargo build -p follicle-model` would recompile some 60 crates with other features).
    cargo test --workspace --no-run
else
    cargo build --release -p follicle-model
fi
target_dir="${CARGO_TARGET_DIR:-target}"
bin="$target_dir/$out_dir/follicle"
[ -x "$bin" ] || { echo "bench/ci_check.sh: ERROR: $bin not found after the build" >&2; exit 1; }
python3 bench/opensees_compare.py --check --points 20 --binary "$bin"
