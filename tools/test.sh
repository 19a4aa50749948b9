#!/usr/bin/env bash
# The test command: the Rust suites (cargo test), then the Python package's (pytest, in a venv
# this makes under target/, with the pinned oracles of python/requirements-test.txt).
#   bash tools/test.sh [cargo test arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --workspace --locked "$@"
venv=target/pyvenv
export PATH="$PWD/$venv/bin:$PATH"  # maturin, for the build without isolation
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
echo "== the Python package: pip install ./python, then pytest python/tests"
"$venv/bin/pip" install -q --disable-pip-version-check -r python/requirements-test.txt
"$venv/bin/pip" install -q --disable-pip-version-check --no-build-isolation ./python
"$venv/bin/python" -m pytest -q python/tests
