#!/usr/bin/env bash
# Builds the Python package (python/, PyO3 + maturin, abi3) into a venv and runs its pytest
# suite. Usage: scripts/python-test.sh [pytest args…]   (VENV=dir; default python/.venv)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=$(realpath -m "${VENV:-python/.venv}")
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/pip" install -q --disable-pip-version-check maturin pyarrow pytest pyulog numpy pyspark duckdb
# The tests compare with the CLI (the reference front end of the same library): debug is enough.
cargo build -q -p drivecycle-cli
# Debug: the suite runs in seconds either way, and a release build of arrow and the library
# crates takes several times longer than debug on 2 cores (release is for scripts/bench-python.py).
(cd python && VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" maturin develop -q)
cd "$ROOT/python"
exec "$VENV/bin/python" -m pytest -q tests "$@"
