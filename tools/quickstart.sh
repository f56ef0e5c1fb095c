#!/usr/bin/env bash
# The main job in one command (tools/quickstart.py: environment, synthetic world, labels, sup-only vs
# Semi-BEVseg at 10 %, evaluation, report). This wrapper only does what needs no Python stack: it creates
# .venv with tools/setup_env.sh when it is missing, then runs tools/quickstart.py with that python.
#
#   bash tools/quickstart.sh      # default: ~14 min on 2 free cores once .venv exists (measured: 13:50)
#   bash tools/quickstart.sh --tiny --out-dir /tmp/qs --data-root /tmp/qs/world   # smoke run, ~4 CPU-minutes
#   bash tools/quickstart.sh --help   # every option and its environment variable
#
# QUICKSTART_PYTHON: the python to run it with (default .venv/bin/python).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PYTHON="${QUICKSTART_PYTHON:-$ROOT/.venv/bin/python}"
if [[ ! -x "$PYTHON" ]]; then
    if [[ -n "${QUICKSTART_PYTHON:-}" ]]; then
        echo "quickstart.sh: error: QUICKSTART_PYTHON is not an executable: $PYTHON" >&2
        exit 1
    fi
    # Options and help need no stack (tools/quickstart.py imports it after parsing them).
    for arg in "$@"; do
        if [[ "$arg" == -h || "$arg" == --help ]]; then exec python3 tools/quickstart.py --help; fi
    done
    bash tools/setup_env.sh
fi
exec "$PYTHON" tools/quickstart.py "$@"
