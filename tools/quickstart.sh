#!/usr/bin/env bash
# The main job in one command: environment, synthetic nuScenes-format world, BEV labels and 10 % label split,
# sup-only and Semi-BEVseg training with the CPU configs, evaluation of the final teachers, and a report
# folder (per-class IoU side by side, training curves, BEV panels, metrics JSON).
#
#   bash tools/quickstart.sh      # default: ~14 min on 2 free cores once .venv exists (measured: 13:50)
#   bash tools/quickstart.sh --tiny --out-dir /tmp/qs --data-root /tmp/qs/world   # smoke run, ~4 CPU-minutes
#
# Every knob is a flag or an environment variable (flags win):
#   --out-dir DIR            QUICKSTART_OUT_DIR           work_dirs/quickstart  (runs, configs, report/)
#   --data-root DIR          QUICKSTART_DATA_ROOT         data/synthetic-nuscenes
#   --scenes N               QUICKSTART_SCENES            8     synthetic scenes (3/4 train, 1/4 val)
#   --samples-per-scene N    QUICKSTART_SAMPLES_PER_SCENE 20    keyframes per scene (x 6 cameras)
#   --iters N                QUICKSTART_ITERS             200   training iterations of each run
#   --val-interval N         QUICKSTART_VAL_INTERVAL      50    validation (teacher + student) every N iterations
#   --val-samples N          QUICKSTART_VAL_SAMPLES       24    validation images during training (spread over
#                                                               the val scenes; 0: all of them)
#   --test-samples N         QUICKSTART_TEST_SAMPLES      0     images of the final evaluation (0: the whole
#                                                               validation split)
#   --workers N              QUICKSTART_WORKERS           2     processes generating the world and labels
#   --panels N               QUICKSTART_PANELS            4     comparison panels in the report
#   --methods "A B ..."      QUICKSTART_METHODS           "sup-only semibevseg"  runs to train and compare, the
#                                                               first is the baseline; any of sup-only semibevseg
#                                                               pi-model mean-teacher cps unimatch
#   --seed N                 QUICKSTART_SEED              0     training seed of every run (randomness.seed)
#   --skip-setup             QUICKSTART_SKIP_SETUP=1            use QUICKSTART_PYTHON (default .venv/bin/python)
#                                                               without running tools/setup_env.sh
#   --tiny                   a minimal setting: 2 scenes x 6 keyframes, 4 iterations, validation every 2
#                            and the final evaluation on 6 images
# A repeated run reuses the world (when generated with the same settings), the labels, and any run already
# trained with an identical config.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

OUT_DIR="${QUICKSTART_OUT_DIR:-work_dirs/quickstart}"
DATA_ROOT="${QUICKSTART_DATA_ROOT:-data/synthetic-nuscenes}"
SCENES="${QUICKSTART_SCENES:-8}"
SAMPLES_PER_SCENE="${QUICKSTART_SAMPLES_PER_SCENE:-20}"
ITERS="${QUICKSTART_ITERS:-200}"
VAL_INTERVAL="${QUICKSTART_VAL_INTERVAL:-50}"
WORKERS="${QUICKSTART_WORKERS:-2}"
VAL_SAMPLES="${QUICKSTART_VAL_SAMPLES:-24}"
TEST_SAMPLES="${QUICKSTART_TEST_SAMPLES:-0}"
PANELS="${QUICKSTART_PANELS:-4}"
METHODS="${QUICKSTART_METHODS:-sup-only semibevseg}"
SEED="${QUICKSTART_SEED:-0}"
SKIP_SETUP="${QUICKSTART_SKIP_SETUP:-0}"
PYTHON="${QUICKSTART_PYTHON:-$ROOT/.venv/bin/python}"
LABEL_RATIO=0.1
# The CPU config of each method; all share the ResNet-18 PON, the data and the schedule.
KNOWN_METHODS="sup-only semibevseg pi-model mean-teacher cps unimatch"
config_of() {
    case "$1" in
        sup-only) echo configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py ;;
        semibevseg) echo configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py ;;
        pi-model|mean-teacher|cps|unimatch)
            echo "configs/baselines/$1_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py" ;;
        *) return 1 ;;
    esac
}
describe() {
    case "$1" in
        sup-only) echo "sup-only PON on the labeled ${LABEL_RATIO} subset" ;;
        semibevseg) echo "Semi-BEVseg (Mean Teacher + consistency + conjoint rotation, its teacher evaluated)" ;;
        pi-model) echo "Pi-Model (flip consistency, one network)" ;;
        mean-teacher) echo "Mean Teacher (segmentation consistency, its teacher evaluated)" ;;
        cps) echo "CPS (cross pseudo-supervision, network 1 evaluated)" ;;
        unimatch) echo "UniMatch (weak-to-strong, two strong views + feature dropout)" ;;
    esac
}

usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "${BASH_SOURCE[0]}"; }
need_value() { [[ $# -ge 2 && -n "$2" ]] || { echo "quickstart.sh: error: $1 needs a value" >&2; exit 2; }; }
while [[ $# -gt 0 ]]; do
    case "$1" in
        --out-dir) need_value "$@"; OUT_DIR="$2"; shift 2 ;;
        --data-root) need_value "$@"; DATA_ROOT="$2"; shift 2 ;;
        --scenes) need_value "$@"; SCENES="$2"; shift 2 ;;
        --samples-per-scene) need_value "$@"; SAMPLES_PER_SCENE="$2"; shift 2 ;;
        --iters) need_value "$@"; ITERS="$2"; shift 2 ;;
        --val-interval) need_value "$@"; VAL_INTERVAL="$2"; shift 2 ;;
        --workers) need_value "$@"; WORKERS="$2"; shift 2 ;;
        --val-samples) need_value "$@"; VAL_SAMPLES="$2"; shift 2 ;;
        --test-samples) need_value "$@"; TEST_SAMPLES="$2"; shift 2 ;;
        --panels) need_value "$@"; PANELS="$2"; shift 2 ;;
        --methods) need_value "$@"; METHODS="$2"; shift 2 ;;
        --seed) need_value "$@"; SEED="$2"; shift 2 ;;
        --skip-setup) SKIP_SETUP=1; shift ;;
        --tiny) SCENES=2; SAMPLES_PER_SCENE=6; ITERS=4; VAL_INTERVAL=2; VAL_SAMPLES=6; TEST_SAMPLES=6; PANELS=2; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "quickstart.sh: error: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
done
for pair in "scenes:$SCENES" "samples-per-scene:$SAMPLES_PER_SCENE" "iters:$ITERS" "val-interval:$VAL_INTERVAL" \
            "workers:$WORKERS" "val-samples:$VAL_SAMPLES" "test-samples:$TEST_SAMPLES" "panels:$PANELS" "seed:$SEED"; do
    value="${pair#*:}"
    if ! [[ "$value" =~ ^[0-9]+$ ]]; then
        echo "quickstart.sh: error: --${pair%%:*} must be a whole number, got '$value'" >&2; exit 2
    fi
done
if (( SCENES < 2 )); then echo "quickstart.sh: error: --scenes must be >= 2 (train and val scenes)" >&2; exit 2; fi
read -r -a METHOD_LIST <<< "$METHODS"
if (( ${#METHOD_LIST[@]} == 0 )); then echo "quickstart.sh: error: --methods is empty" >&2; exit 2; fi
for name in "${METHOD_LIST[@]}"; do
    if ! config_of "$name" > /dev/null; then
        echo "quickstart.sh: error: unknown method '$name' in --methods (expected any of: $KNOWN_METHODS)" >&2
        exit 2
    fi
done
if [[ "$(printf '%s\n' "${METHOD_LIST[@]}" | sort | uniq -d)" != "" ]]; then
    echo "quickstart.sh: error: --methods names a method twice: $METHODS" >&2; exit 2
fi
if (( ITERS < 1 || VAL_INTERVAL < 1 || VAL_INTERVAL > ITERS )); then
    echo "quickstart.sh: error: need --iters >= 1 and 1 <= --val-interval <= --iters" >&2; exit 2
fi

export PYTHONUNBUFFERED=1
STAGES=6
START=$SECONDS
stage() { printf '\n[quickstart %s/%s | %s] %s\n' "$1" "$STAGES" "$(elapsed)" "$2"; }
elapsed() { local s=$((SECONDS - START)); printf '%02d:%02d' $((s / 60)) $((s % 60)); }
# Training / testing output goes to a log file; the console shows the iteration and metric lines as they
# come (a read loop: awk implementations such as mawk buffer their input when it is a pipe).
progress() {
    local line pattern='Iter\((train|val|test)\)|best checkpoint|Error|error:'
    while IFS= read -r line; do
        if [[ "$line" =~ $pattern ]]; then printf '    %s\n' "$line"; fi
    done
}
run_logged() {
    local log="$1"; shift
    if ! "$@" 2>&1 | tee "$log" | progress; then
        echo "quickstart.sh: error: '$*' failed; last lines of $log:" >&2
        tail -n 30 "$log" >&2
        exit 1
    fi
}

stage 1 "environment"
if [[ "$SKIP_SETUP" == 1 ]]; then
    echo "    skipping tools/setup_env.sh; python: $PYTHON"
else
    bash tools/setup_env.sh
fi
[[ -x "$PYTHON" ]] || { echo "quickstart.sh: error: python not found at $PYTHON" >&2; exit 1; }
mkdir -p "$OUT_DIR"

stage 2 "synthetic nuScenes-format world: $SCENES scenes x $SAMPLES_PER_SCENE keyframes x 6 cameras -> $DATA_ROOT"
world_stamp="$DATA_ROOT/.quickstart-world"
world_settings="scenes=$SCENES samples_per_scene=$SAMPLES_PER_SCENE seed=0"
if [[ -f "$world_stamp" && "$(cat "$world_stamp")" == "$world_settings" ]]; then
    echo "    reusing the world in $DATA_ROOT (same settings)"
elif [[ -f "$DATA_ROOT/v1.0-mini/scene.json" && ! -f "$world_stamp" ]]; then
    echo "    reusing the dataroot in $DATA_ROOT, which this script did not generate"
    echo "    (to regenerate, delete it or pass --data-root)"
else
    if [[ -f "$world_stamp" ]]; then
        echo "    settings changed ($(cat "$world_stamp") -> $world_settings): regenerating"
        rm -rf "$DATA_ROOT"  # a folder this script generated (it holds the stamp)
    fi
    "$PYTHON" tools/create_data.py synthetic --out-dir "$DATA_ROOT" --scenes "$SCENES" \
        --samples-per-scene "$SAMPLES_PER_SCENE" --workers "$WORKERS" > "$OUT_DIR/create_world.log" 2>&1 &
    world_pid=$!
    total_images=$((SCENES * SAMPLES_PER_SCENE * 6))
    ticks=0
    while kill -0 "$world_pid" 2>/dev/null; do  # progress every 15 s: camera images rendered so far
        sleep 1
        if (( ++ticks % 15 == 0 )); then
            rendered=$(find "$DATA_ROOT/samples" -name '*.jpg' 2>/dev/null | wc -l)
            echo "    $rendered / $total_images camera images rendered [$(elapsed)]"
        fi
    done
    if ! wait "$world_pid"; then
        echo "quickstart.sh: error: generating the world failed; last lines of $OUT_DIR/create_world.log:" >&2
        tail -n 20 "$OUT_DIR/create_world.log" >&2
        exit 1
    fi
    echo "$world_settings" > "$world_stamp"
    echo "    done; summary in $OUT_DIR/create_world.log"
fi

stage 3 "BEV labels, info files and the ${LABEL_RATIO} label split"
"$PYTHON" tools/create_data.py nuscenes --root-path "$DATA_ROOT" --version v1.0-mini --out-dir "$DATA_ROOT" \
    --workers "$WORKERS" --no-progress | sed 's/^/    /'
"$PYTHON" tools/misc/split_labeled.py "$DATA_ROOT/semibevseg_infos_train.json" --ratios "$LABEL_RATIO" | sed 's/^/    /'

# One shortened config per run, written next to its outputs (the run can be repeated from it). One loader
# worker: a 400 x 300 sample loads in a few ms against seconds per CPU step, and spare cores go to torch.
derive() {
    "$PYTHON" tools/misc/quickstart_config.py "$1" "$2" --data-root "$DATA_ROOT" --max-iters "$ITERS" \
        --val-interval "$VAL_INTERVAL" --num-workers 1 --val-samples "$VAL_SAMPLES" \
        --test-samples "$TEST_SAMPLES" \
        --cfg-options "randomness.seed=$SEED" "${@:3}" | sed 's/^/    /'
}
train_run() {  # name, config
    local name="$1" config="$2" work_dir="$OUT_DIR/$1"
    if [[ -f "$work_dir/iter_$ITERS.pth" && -f "$work_dir/config.py" ]] && cmp -s "$config" "$work_dir/config.py"; then
        echo "    $name is already trained with this config: $work_dir/iter_$ITERS.pth"
        return
    fi
    rm -rf "$work_dir"
    mkdir -p "$work_dir"
    run_logged "$OUT_DIR/$name.train.log" "$PYTHON" tools/train.py "$config" --work-dir "$work_dir"
    cp "$config" "$work_dir/config.py"
}
mkdir -p "$OUT_DIR/configs"
for name in "${METHOD_LIST[@]}"; do
    if [[ "$name" == sup-only ]]; then
        derive "$(config_of "$name")" "$OUT_DIR/configs/$name.py" \
            "train_dataloader.dataset.ann_file=semibevseg_infos_train_labeled-$LABEL_RATIO.json"
    else
        derive "$(config_of "$name")" "$OUT_DIR/configs/$name.py"
    fi
done

stage 4 "training ${#METHOD_LIST[@]} runs at ${LABEL_RATIO} labels: $ITERS iterations each, validation every $VAL_INTERVAL, seed $SEED"
for index in "${!METHOD_LIST[@]}"; do
    name="${METHOD_LIST[$index]}"
    echo "  [$((index + 1))/${#METHOD_LIST[@]} | $(elapsed)] $(describe "$name")"
    train_run "$name" "$OUT_DIR/configs/$name.py"
done

stage 5 "evaluating the final models on the validation split"
for name in "${METHOD_LIST[@]}"; do
    run_logged "$OUT_DIR/$name.test.log" "$PYTHON" tools/test.py "$OUT_DIR/configs/$name.py" \
        "$OUT_DIR/$name/iter_$ITERS.pth" --work-dir "$OUT_DIR/$name/test" --out-metrics "$OUT_DIR/$name/test_metrics.json"
done

stage 6 "report"
report_runs=()
for name in "${METHOD_LIST[@]}"; do
    report_runs+=(--run "$name" "$OUT_DIR/$name" "$OUT_DIR/configs/$name.py" "$OUT_DIR/$name/iter_$ITERS.pth"
                  "$OUT_DIR/$name/test_metrics.json")
done
"$PYTHON" tools/analysis_tools/quickstart_report.py --out-dir "$OUT_DIR/report" --num-panels "$PANELS" \
    --title "${METHODS// / vs }, ${LABEL_RATIO} labels, $ITERS iterations, seed $SEED, synthetic world" \
    "${report_runs[@]}"
echo
echo "[quickstart] finished in $(elapsed); report in $OUT_DIR/report"
