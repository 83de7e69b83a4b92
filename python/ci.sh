#!/usr/bin/env bash
# CI of the Python package (called from .ci/run): a fresh virtual environment, the package built
# and installed by `pip install ./python` (PyPI's maturin as the build backend, in the
# workspace's target dir so that the release build of fem-model etc. is shared with
# bench/ci_check.sh), pytest against the `follicle` binary, and the examples with matplotlib's
# non-interactive backend. FEM_CHECK_PROFILE=dev (set by .ci/run) builds the module and the CLI
# unoptimised, reusing what `cargo test --workspace` compiled, instead of a second, optimised
# build of the workspace; the default is release, what `pip install ./python` gives users.
set -euo pipefail
cd "$(dirname "$0")/.."
target="$(realpath -m "${CARGO_TARGET_DIR:-target}")"
export CARGO_TARGET_DIR="$target"
venv="$target/py-venv"
profile="${FEM_CHECK_PROFILE:-release}"
if [ "$profile" = dev ]; then
    export MATURIN_PEP517_ARGS="--profile dev"
fi
python3 -m venv --clear "$venv"
py="$venv/bin/python"
"$py" -m pip install --quiet --disable-pip-version-check ./python
"$py" -m pip install --quiet --disable-pip-version-check pytest pandas pyarrow matplotlib "dask[distributed]"
# The CLI the tests compare with (already built by bench/ci_check.sh in .ci/run).
FOLLICLE_BIN="$(bash bench/cli_binary.sh)"
export FOLLICLE_BIN MPLBACKEND=Agg
# Run from the tests' folder so that `import follicle_fem` finds the installed package, not the
# source folder python/follicle_fem (which has no native module).
(cd python/tests && "$py" -m pytest -q -p no:cacheprovider .)
out="$target/py-examples"
rm -rf "$out"
for example in examples/python/*.py; do
    echo "python/ci.sh: running $example"
    "$py" "$example" --out "$out"
done
echo "python/ci.sh: examples wrote $(find "$out" -type f | wc -l) files to $out"
