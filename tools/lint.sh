#!/usr/bin/env bash
# The project's lint step (run by .ci/run before the tests): flake8, isort --check-only and yapf --diff over
# the project's Python files, with setup.cfg's settings and requirements/lint.txt's versions (tools/setup_env.sh
# installs them into .venv). `bash tools/lint.sh --fix` first formats in place (isort, then yapf).
# Exit status: 0 clean, 1 findings (each tool's are printed), 2 tools missing or at other versions.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
python="${LINT_PYTHON:-$ROOT/.venv/bin/python}"
paths=(projects tools tests benchmarks configs setup.py)
fix=0
for arg in "$@"; do
    case "$arg" in
        --fix) fix=1 ;;
        *) echo "usage: bash tools/lint.sh [--fix]" >&2; exit 2 ;;
    esac
done
if [[ ! -x "$python" ]]; then
    echo "[lint] $python not found: run 'bash tools/setup_env.sh' (it installs requirements/lint.txt)" >&2
    exit 2
fi
"$python" - <<'PY' || exit 2
import importlib.metadata
import sys

wanted = [line.split('#', 1)[0].strip() for line in open('requirements/lint.txt')]
wrong = []
for requirement in filter(None, wanted):
    name, version = requirement.split('==')
    try:
        found = importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        found = 'not installed'
    if found != version:
        wrong.append(f'{name}=={version} ({found})')
if wrong:
    sys.exit(f'[lint] {sys.prefix} lacks the pinned lint tools: {", ".join(wrong)}; install them with '
             "'bash tools/setup_env.sh' (or 'pip install -r requirements/lint.txt')")
PY
if [[ "$fix" == 1 ]]; then
    "$python" -m isort -q "${paths[@]}"
    "$python" -m yapf -i -r "${paths[@]}"
fi
status=0
echo "[lint] flake8"
"$python" -m flake8 "${paths[@]}" || status=1
echo "[lint] isort --check-only"
"$python" -m isort -q --check-only --diff "${paths[@]}" || status=1
echo "[lint] yapf --diff"
"$python" -m yapf --diff -r "${paths[@]}" || status=1
if [[ "$status" == 0 ]]; then
    echo "[lint] passed"
else
    echo "[lint] failed: see the findings above ('bash tools/lint.sh --fix' applies isort and yapf)" >&2
fi
exit "$status"
