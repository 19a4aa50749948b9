"""Shared fixtures: the CLI binary the Python results are compared with."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    """The `gyroarray` binary of this checkout: $GYROARRAY_CLI, else built here with the
    profile `cargo test` builds it with (optimised, in target/debug)."""
    given = os.environ.get("GYROARRAY_CLI")
    if given:
        path = Path(given)
    else:
        build = ["cargo", "build", "-q", "-p", "gyroarray-cli", "--locked", "--profile", "test"]
        subprocess.run(build, cwd=ROOT, check=True)
        path = ROOT / "target" / "debug" / "gyroarray"
    assert path.is_file(), f"no gyroarray binary at {path}"
    return str(path)
