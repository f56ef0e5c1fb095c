#!/usr/bin/env bash
# The project's test command: sets up .venv if needed (tools/setup_env.sh), then runs the CPU test suite.
# Extra arguments go to pytest, e.g. `bash tools/run_tests.sh tests/test_structures -x`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash tools/setup_env.sh
exec "$ROOT/.venv/bin/python" -m pytest "$@"
