#!/usr/bin/env bash
# Idempotent install of what bench/opensees_compare.py needs, on a fresh Debian machine as root.
#   - libblas3, liblapack3: shared libraries the OpenSeesPy binary wheel links against
#   - openseespy, numpy:    pinned Python packages (PyPI)
# Non-interactive (CI runs as root with no stdin); any failure stops the script with a message.
set -euo pipefail

# openseespy 3.8.0.0 requires Python >= 3.12; 3.7.1.2 is the newest that installs on 3.11 (and 3.8-3.12).
# openseespylinux is the wheel carrying the native library; pin it too so the solver version is fixed.
OPENSEESPY_VERSION="3.7.1.2"
NUMPY_VERSION="2.3.5"
PYTHON="${PYTHON:-python3}"

die() { echo "bench/setup.sh: ERROR: $*" >&2; exit 1; }

export DEBIAN_FRONTEND=noninteractive

# --- system libraries (skip apt entirely when both are already installed) ---
need_apt=()
for pkg in libblas3 liblapack3; do
    if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
        need_apt+=("$pkg")
    fi
done
if [ "${#need_apt[@]}" -gt 0 ]; then
    command -v apt-get >/dev/null || die "apt-get not found; install ${need_apt[*]} by hand"
    [ "$(id -u)" -eq 0 ] || die "installing ${need_apt[*]} needs root"
    # apt-get update only when the package lists are missing (fresh image) or an install fails.
    if ! apt-get install -y --no-install-recommends "${need_apt[@]}" </dev/null; then
        apt-get update </dev/null || die "apt-get update failed"
        apt-get install -y --no-install-recommends "${need_apt[@]}" </dev/null \
            || die "apt-get install ${need_apt[*]} failed"
    fi
fi

# --- Python packages (pip is a no-op when the pinned versions are present) ---
"$PYTHON" -m pip --version >/dev/null 2>&1 || die "$PYTHON -m pip is not available"
"$PYTHON" -m pip install --no-input --disable-pip-version-check \
    "openseespy==${OPENSEESPY_VERSION}" "openseespylinux==${OPENSEESPY_VERSION}" \
    "numpy==${NUMPY_VERSION}" </dev/null \
    || die "pip install openseespy==${OPENSEESPY_VERSION} numpy==${NUMPY_VERSION} failed"

# --- smoke test: importing openseespy loads the native library (fails if BLAS/LAPACK are missing) ---
"$PYTHON" -c "import numpy, openseespy.opensees as ops; ops.wipe()" \
    || die "openseespy/numpy installed but 'import openseespy.opensees' fails"
echo "bench/setup.sh: ok (openseespy ${OPENSEESPY_VERSION}, numpy ${NUMPY_VERSION})"
