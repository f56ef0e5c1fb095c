#!/usr/bin/env bash
# One-command environment: creates .venv/ at the repository root with the pinned OpenMMLab stack.
# mmcv 2.1.0 is compiled from source once per machine; its wheel is cached outside the repository
# (SEMIBEVSEG_CACHE, default ~/.cache/semibevseg) so a repeat setup only installs.
set -euo pipefail
repo_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo_root"
python_bin="${PYTHON:-python3.11}"
command -v "$python_bin" >/dev/null || python_bin=python3
venv="$repo_root/.venv"
stamp="$venv/.semibevseg-stack"
requirements_hash="$(cat requirements/*.txt setup.py | sha256sum | cut -c1-16)"
if [[ -f "$stamp" && "$(cat "$stamp")" == "$requirements_hash" ]]; then
    echo "[setup] .venv is up to date"
    exit 0
fi
[[ -x "$venv/bin/python" ]] || "$python_bin" -m venv "$venv"
pip=("$venv/bin/python" -m pip install --disable-pip-version-check -q)
echo "[setup] installing torch and build tools"
"${pip[@]}" -r requirements/build.txt
torch_version="$("$venv/bin/python" -c 'import torch; print(torch.__version__.split("+")[0])')"
python_tag="$("$venv/bin/python" -c 'import sys; print(f"cp{sys.version_info.major}{sys.version_info.minor}")')"
cache="${SEMIBEVSEG_CACHE:-$HOME/.cache/semibevseg}/wheels/mmcv-2.1.0-torch${torch_version}-${python_tag}-$(uname -m)"
mkdir -p "$cache"
if ! ls "$cache"/mmcv-2.1.0-*.whl >/dev/null 2>&1; then
    echo "[setup] compiling mmcv 2.1.0 with ops (about 10 min on 2 cores, once per machine) into $cache"
    tmp_wheel_dir="$(mktemp -d "$cache/build.XXXXXX")"
    # mmcv 2.1.0's setup.py needs setuptools<70, torch 2.13 wants >=77: downgrade only for the compile.
    "${pip[@]}" "setuptools<70"
    MMCV_WITH_OPS=1 MAX_JOBS="${MAX_JOBS:-$(nproc)}" "$venv/bin/python" -m pip wheel -q --no-build-isolation \
        --no-deps mmcv==2.1.0 -w "$tmp_wheel_dir"
    mv "$tmp_wheel_dir"/mmcv-2.1.0-*.whl "$cache"/  # atomic within one file system: no half-written cache
    rm -rf "$tmp_wheel_dir"
    "${pip[@]}" "setuptools>=77.0.3"
fi
echo "[setup] installing mmcv from $cache"
"${pip[@]}" "$cache"/mmcv-2.1.0-*.whl
echo "[setup] installing the OpenMMLab stack"
"${pip[@]}" -r requirements/runtime.txt -r requirements/tests.txt
"${pip[@]}" --no-build-isolation --no-deps -e .
"$venv/bin/python" -c "import mmcv.ops, mmdet3d.models, mmseg.models, nuscenes, projects.SemiBEVSeg.semibevseg"
echo "$requirements_hash" > "$stamp"
echo "[setup] done: activate with 'source .venv/bin/activate'"
