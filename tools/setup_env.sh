#!/usr/bin/env bash
# One-command environment: creates .venv/ at the repository root with the pinned OpenMMLab stack.
# mmcv 2.1.0 is compiled from source once per machine; its wheel is cached outside the repository
# (SEMIBEVSEG_CACHE, default ~/.cache/semibevseg), keyed by torch version and build, ops flavour (CPU, or
# CUDA with FORCE_CUDA=1 when nvcc and a CUDA torch are present; see tools/misc/mmcv_build_plan.py), Python
# and architecture, so a repeat setup only installs and a CPU-only wheel is never reused on a CUDA machine.
# SEMIBEVSEG_SETUP_DRY_RUN=1: with an existing .venv, print the mmcv plan (flavour, cache, action) and stop.
set -euo pipefail
repo_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo_root"
python_bin="${PYTHON:-python3.11}"
command -v "$python_bin" >/dev/null || python_bin=python3
venv="$repo_root/.venv"
stamp="$venv/.semibevseg-stack"
dry_run="${SEMIBEVSEG_SETUP_DRY_RUN:-0}"
cache_root="${SEMIBEVSEG_CACHE:-$HOME/.cache/semibevseg}"
requirements_hash="$(cat requirements/*.txt setup.py | sha256sum | cut -c1-16)"
if [[ "$dry_run" != 1 && -f "$stamp" && "$(cat "$stamp")" == "$requirements_hash" ]]; then
    echo "[setup] .venv is up to date"
    exit 0
fi
pip=("$venv/bin/python" -m pip install --disable-pip-version-check -q)
if [[ "$dry_run" == 1 ]]; then
    [[ -x "$venv/bin/python" ]] || { echo "[setup] dry run: $venv does not exist yet" >&2; exit 1; }
else
    [[ -x "$venv/bin/python" ]] || "$python_bin" -m venv "$venv"
    echo "[setup] installing torch, numpy and build tools"
    "${pip[@]}" -r requirements/build.txt
fi
plan_output="$("$venv/bin/python" tools/misc/mmcv_build_plan.py --cache-root "$cache_root")" || exit 1
declare -A plan=()
while IFS='=' read -r key value; do
    [[ -n "$key" ]] && plan["$key"]="$value"
done <<< "$plan_output"
cache="${plan[cache_dir]}"
legacy="${plan[legacy_dir]}"
if compgen -G "$cache/mmcv-2.1.0-*.whl" >/dev/null; then
    action=reuse
elif [[ -n "$legacy" ]] && compgen -G "$legacy/mmcv-2.1.0-*.whl" >/dev/null; then
    action=migrate  # a wheel of an earlier set-up (un-keyed cache): CPU torch, so CPU ops, as this one needs
else
    action=compile
fi
if [[ "$dry_run" == 1 ]]; then
    echo "flavour=${plan[flavour]} force_cuda=${plan[force_cuda]} action=$action cache=$cache"
    exit 0
fi
mkdir -p "$cache"
if [[ "$action" == migrate ]]; then
    echo "[setup] reusing the mmcv wheel of $legacy (CPU build) under $cache"
    tmp_wheel_dir="$(mktemp -d "$cache/migrate.XXXXXX")"
    cp "$legacy"/mmcv-2.1.0-*.whl "$tmp_wheel_dir"/
    mv "$tmp_wheel_dir"/mmcv-2.1.0-*.whl "$cache"/  # atomic within one file system: no half-written cache
    rm -rf "$tmp_wheel_dir"
elif [[ "$action" == compile ]]; then
    echo "[setup] compiling mmcv 2.1.0 with ${plan[flavour]} ops (FORCE_CUDA=${plan[force_cuda]}; about 10 min" \
         "on 2 cores for CPU ops, once per machine) into $cache"
    tmp_wheel_dir="$(mktemp -d "$cache/build.XXXXXX")"
    # mmcv 2.1.0's setup.py needs setuptools<70, torch 2.13 wants >=77: downgrade only for the compile
    # (--no-warn-conflicts: pip would otherwise report torch's requirement as an ERROR for these minutes).
    "${pip[@]}" --no-warn-conflicts "setuptools<70"
    MMCV_WITH_OPS=1 FORCE_CUDA="${plan[force_cuda]}" MAX_JOBS="${MAX_JOBS:-$(nproc)}" \
        "$venv/bin/python" -m pip wheel -q --no-build-isolation --no-deps mmcv==2.1.0 -w "$tmp_wheel_dir"
    mv "$tmp_wheel_dir"/mmcv-2.1.0-*.whl "$cache"/  # atomic within one file system: no half-written cache
    rm -rf "$tmp_wheel_dir"
    "${pip[@]}" "setuptools>=77.0.3"
fi
echo "[setup] installing mmcv (${plan[flavour]} ops) from $cache"
"${pip[@]}" "$cache"/mmcv-2.1.0-*.whl
echo "[setup] installing the OpenMMLab stack, the test and the lint tools"
"${pip[@]}" -r requirements/runtime.txt -r requirements/tests.txt -r requirements/lint.txt
"${pip[@]}" --no-build-isolation --no-deps -e .
"$venv/bin/python" -c "import mmcv.ops, mmdet3d.models, mmseg.models, nuscenes, projects.SemiBEVSeg.semibevseg"
"$venv/bin/python" tools/misc/mmcv_build_plan.py --verify "${plan[cuda_ops]}"
echo "[setup] compiling the fused GroupNorm kernel (about 30 s, cached per machine; torch's kernels if it fails)"
"$venv/bin/python" -c "from projects.SemiBEVSeg.semibevseg.models.layers import load_fused_group_norm as load; load()"
echo "$requirements_hash" > "$stamp"
echo "[setup] done: activate with 'source .venv/bin/activate'"
