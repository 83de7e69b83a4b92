#!/usr/bin/env bash
# CI agreement check: our solver vs OpenSees on 20 random parameter sets of the Luo 2021 model.
#   1. bench/setup.sh    installs libblas3/liblapack3, openseespy and numpy (idempotent)
#   2. bench/cli_binary.sh  our CLI: the release build, or with FEM_CHECK_PROFILE=dev (as .ci/run
#                        sets it) the debug build `cargo test --workspace` has just made
#   3. the check         bench/opensees_compare.py --check --points 20 (exit 1 on any disagreement)
set -euo pipefail
cd "$(dirname "$0")/.."

bash bench/setup.sh
bin="$(bash bench/cli_binary.sh)"
python3 bench/opensees_compare.py --check --points 20 --binary "$bin"
