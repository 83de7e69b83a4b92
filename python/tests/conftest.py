"""Shared fixtures: the repository's models and the `follicle` command the tests compare with."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
LUO = MODELS / "luo2021.ron"
DYNAMIC = MODELS / "luo2021-dynamic.ron"
CANTILEVER = MODELS / "examples" / "cantilever.ron"


def follicle_bin():
    """The CLI binary: $FOLLICLE_BIN (python/ci.sh sets it) or the workspace's release build."""
    path = os.environ.get("FOLLICLE_BIN") or str(
        pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "follicle"
    )
    if not os.access(path, os.X_OK):
        pytest.fail(f"no follicle binary at {path}; build it (cargo build --release -p follicle-model) or set FOLLICLE_BIN")
    return path


def cli(*args, check=True):
    """Runs `follicle ARGS` from the repository root; returns the CompletedProcess."""
    p = subprocess.run([follicle_bin(), *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(f"follicle {' '.join(map(str, args))} failed: {p.stderr}")
    return p


def cli_json(*args):
    """`follicle ARGS --json`, parsed."""
    return json.loads(cli(*args, "--json").stdout)


def cli_error(*args):
    """The CLI's error message for ARGS (stderr without the `error: ` prefix)."""
    p = cli(*args, check=False)
    assert p.returncode != 0, f"follicle {args} should fail"
    text = p.stderr.strip()
    assert text.startswith("error: "), text
    return text[len("error: "):]


@pytest.fixture(autouse=True)
def _at_root(monkeypatch):
    """Relative model paths as the CLI sees them: the tests run in the repository root."""
    monkeypatch.chdir(ROOT)
