"""Seconds per training iteration, peak memory and inference images/s of a BEV segmentor config.

Runs the model's real ``train_step`` (data preprocessor, loss, backward, optimiser update through the
config's optim wrapper) and ``test_step`` on random images of the config's input size with nuScenes-like
intrinsics and random labels. Each batch size runs in a fresh process so its peak RSS is its own.
Prints one JSON document (and writes it with ``--out``).

Examples:
    python benchmarks/train_step.py --batch-sizes 1 2
    python benchmarks/train_step.py --config configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py
    python benchmarks/train_step.py --device cuda --amp --batch-sizes 4 8
    python benchmarks/train_step.py --step semi --batch-sizes 2   # 2 labeled + 2 unlabeled vs 2 labeled
    python benchmarks/train_step.py --amp --profile              # + where the step's CPU time goes, by kind of op
"""
import argparse
import contextlib
import json
import os.path as osp
import platform
import re
import resource
import subprocess
import sys
import time
from typing import Callable, Dict, List

import numpy as np
import torch

from projects.SemiBEVSeg.semibevseg.analysis import NUSCENES_CAM_FRONT_K, NUSCENES_IMAGE_SIZE
from projects.SemiBEVSeg.semibevseg.fileio import print_json_report

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..'))
DEFAULT_CONFIG = 'configs/pon/pon_r50-fpn_8xb4-25e_nus-bevseg.py'


def parse_args(argv: List[str] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--config', default=DEFAULT_CONFIG, help='model config (default: full PON r50)')
    parser.add_argument('--batch-sizes', type=int, nargs='+', default=[2])
    parser.add_argument(
        '--input-size',
        type=int,
        nargs=2,
        metavar=('W', 'H'),
        default=None,
        help='network input size; default: the config\'s input_size, else 800 600')
    parser.add_argument('--iters', type=int, default=3, help='timed training iterations per batch size')
    parser.add_argument('--warmup', type=int, default=1, help='untimed iterations first')
    parser.add_argument('--infer-iters', type=int, default=3, help='timed inference batches')
    parser.add_argument('--step', default='sup', choices=sorted(STEPS), help='which training step to time')
    parser.add_argument('--device', default='auto', choices=['auto', 'cpu', 'cuda'])
    parser.add_argument(
        '--amp',
        action='store_true',
        help='mixed precision through MixedPrecisionOptimWrapper: bfloat16 autocast on a CPU with '
        'AMX / AVX512-BF16 and on CUDA (float32 where neither is possible)')
    parser.add_argument(
        '--amp-dtype',
        choices=['auto', 'bfloat16', 'float16'],
        default='auto',
        help='with --amp: the autocast dtype (float16: CUDA only, with a loss scaler)')
    parser.add_argument('--threads', type=int, default=None, help='torch CPU threads (default: torch\'s)')
    parser.add_argument('--cfg-options', nargs='+', default=[], help='key=value config overrides')
    parser.add_argument(
        '--profile',
        action='store_true',
        help='after the timed iterations, profile as many more with torch.profiler and report the self CPU '
        'time per iteration by kind of op (convolution, normalisation, copy / cast, ...) and the top ops (the '
        'peak RSS then includes the profiler\'s records)')
    parser.add_argument('--out', help='also write the JSON here')
    parser.add_argument('--worker', action='store_true', help=argparse.SUPPRESS)
    return parser.parse_args(argv)


def load_model_config(args: argparse.Namespace):
    from mmengine.config import DictAction

    from projects.SemiBEVSeg.semibevseg.engine import load_config
    options = {}
    if args.cfg_options:
        namespace = argparse.Namespace()
        DictAction(option_strings=[], dest='options')(None, namespace, args.cfg_options)
        options = namespace.options
    return load_config(args.config, options or None)


def make_batch(batch_size: int, width: int, height: int, seed: int = 0) -> dict:
    """Random uint8 images, per-sample K (slightly different focal / principal point) and random labels."""
    from mmdet3d.structures import Det3DDataSample
    from mmengine.structures import PixelData
    generator = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    samples = []
    for index in range(batch_size):
        K = NUSCENES_CAM_FRONT_K.copy()
        K[0] *= width / NUSCENES_IMAGE_SIZE[0]
        K[1] *= height / NUSCENES_IMAGE_SIZE[1]
        K[:2, :2] *= 1 + rng.uniform(-0.01, 0.01)
        sample = Det3DDataSample(
            metainfo=dict(
                cam2img=K.tolist(),
                img_shape=(height, width),
                ori_shape=(height, width),
                img_path=f'random_{index}.jpg',
                is_labeled=True))
        sample.gt_bev_seg = PixelData(
            label=torch.rand(14, 196, 200, generator=generator) > 0.9,
            valid=torch.rand(1, 196, 200, generator=generator) > 0.2)
        samples.append(sample)
    imgs = [
        torch.randint(0, 256, (3, height, width), dtype=torch.uint8, generator=generator) for _ in range(batch_size)
    ]
    return dict(inputs=dict(img=imgs), data_samples=samples)


def supervised_step(model, optim_wrapper, batch_size: int, width: int, height: int) -> Callable[[], None]:
    """One call = one labeled training iteration through ``model.train_step``."""

    def step() -> None:
        model.train_step(make_batch(batch_size, width, height), optim_wrapper)

    return step


# Training steps a benchmark can time; the semi-supervised step registers itself here.
STEPS: Dict[str, Callable] = {'sup': supervised_step}

# ----------------------------------------------------------------------------------- semi-supervised step
# `--step semi` (a SemiBEVSegmentor config) times one Mean-Teacher iteration on B labeled + B unlabeled
# images and, in a second worker process, the supervised step of the same segmentor (the student's own
# train_step, same optimiser) on the B labeled images, and reports their ratio. The ideal is about 2.3:
# the semi step adds a teacher forward (about 1/3 of a fwd+bwd) and a second student fwd+bwd.
DEFAULT_SEMI_CONFIG = 'configs/semibevseg/semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py'


def semi_batch(batch_size: int, width: int, height: int) -> dict:
    """``batch_size`` labeled samples followed by ``batch_size`` unlabeled ones (no labels)."""
    labeled = make_batch(batch_size, width, height, seed=0)
    unlabeled = make_batch(batch_size, width, height, seed=1)
    for sample in unlabeled['data_samples']:
        sample.set_metainfo(dict(is_labeled=False))
        del sample.gt_bev_seg
    return dict(
        inputs=dict(img=labeled['inputs']['img'] + unlabeled['inputs']['img']),
        data_samples=labeled['data_samples'] + unlabeled['data_samples'])


def check_semi_model(model) -> None:
    if not (hasattr(model, 'teacher') and hasattr(model, 'student')):
        raise ValueError(f'--step semi / semi-sup need a SemiBEVSegmentor config, got {type(model).__name__}')


def semi_step(model, optim_wrapper, batch_size: int, width: int, height: int) -> Callable[[], None]:
    """One call = one semi-supervised iteration (B labeled + B unlabeled) through ``model.train_step``."""
    check_semi_model(model)

    def step() -> None:
        model.train_step(semi_batch(batch_size, width, height), optim_wrapper)

    return step


def semi_reference_step(model, optim_wrapper, batch_size: int, width: int, height: int) -> Callable[[], None]:
    """One call = the student's supervised iteration on B labeled images (the semi step's baseline)."""
    check_semi_model(model)

    def step() -> None:
        model.student.train_step(make_batch(batch_size, width, height), optim_wrapper)

    return step


STEPS.update({'semi': semi_step, 'semi-sup': semi_reference_step})

# Kinds of op for --profile, first match wins. They answer the question mixed precision raises: bfloat16
# speeds up the convolutions (AMX), not the memory-bound rest, and adds casts and layout copies.
OP_KINDS = (
    ('convolution', re.compile(r'convolution')),
    ('normalisation', re.compile(r'group_norm|batch_norm|layer_norm')),
    ('copy_cast', re.compile(r'^aten::(copy_|_to_copy|to|contiguous|clone)$')),
    ('grid_sample', re.compile(r'grid_sampler')),
    ('elementwise',
     re.compile(r'^aten::(_foreach_)?(add|sub|mul|div|addcmul|addcdiv|lerp|sqrt|rsqrt|threshold_backward|'
                r'clamp_min|relu|sigmoid|sigmoid_backward|where|fill|zero|exp|log|pow|neg|abs)_?$')),
)


def op_kind(name: str) -> str:
    """The kind of a profiler event name (``'aten::mkldnn_convolution'`` -> ``'convolution'``), else ``'other'``."""
    return next((kind for kind, pattern in OP_KINDS if pattern.search(name)), 'other')


def profile_step(step: Callable[[], None], iters: int, device: torch.device, top: int = 12) -> dict:
    """Self CPU seconds per iteration of ``iters`` profiled steps, by kind of op and for the ``top`` ops."""
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as profiler:
        for _ in range(iters):
            step()
        synchronize(device)
    events = [event for event in profiler.key_averages() if event.self_cpu_time_total > 0]
    by_kind: Dict[str, float] = {}
    for event in events:
        kind = op_kind(event.key)
        by_kind[kind] = by_kind.get(kind, 0.0) + event.self_cpu_time_total / 1e6 / iters
    events.sort(key=lambda event: event.self_cpu_time_total, reverse=True)
    return dict(
        iters=iters,
        self_cpu_seconds_per_iter=round(sum(by_kind.values()), 4),
        by_kind={
            kind: round(seconds, 4)
            for kind, seconds in sorted(by_kind.items(), key=lambda item: -item[1])
        },
        top_ops=[
            dict(
                name=event.key,
                kind=op_kind(event.key),
                self_cpu_seconds_per_iter=round(event.self_cpu_time_total / 1e6 / iters, 4),
                calls_per_iter=event.count / iters) for event in events[:top]
        ])


def peak_rss_bytes() -> int:
    usage = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return usage if platform.system() == 'Darwin' else usage * 1024


def synchronize(device: torch.device) -> None:
    if device.type == 'cuda':
        torch.cuda.synchronize(device)


def run_worker(args: argparse.Namespace) -> dict:
    """Time one batch size in this process."""
    from mmdet3d.registry import MODELS
    from mmengine.optim import build_optim_wrapper
    from mmengine.registry import DefaultScope

    import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)

    if args.threads:
        torch.set_num_threads(args.threads)
    device = torch.device('cuda' if args.device == 'cuda' or (
        args.device == 'auto' and torch.cuda.is_available()) else 'cpu')
    cfg = load_model_config(args)
    width, height = args.input_size or cfg.get('input_size', (800, 600))
    batch_size = args.batch_sizes[0]
    DefaultScope.get_instance('benchmark', scope_name=cfg.get('default_scope', 'mmdet3d'))
    torch.manual_seed(0)
    model = MODELS.build(cfg.model).to(device)  # random weights: speed does not depend on them
    optim_cfg = cfg.optim_wrapper.copy()
    if args.amp:
        optim_cfg.update(type='MixedPrecisionOptimWrapper', dtype=args.amp_dtype, device_type=device.type)
    elif optim_cfg.get('type') == 'MixedPrecisionOptimWrapper':
        optim_cfg.update(dtype='float32')  # without --amp the benchmark times float32, whatever the config says
    optim_wrapper = build_optim_wrapper(model, optim_cfg)
    precision = getattr(optim_wrapper, 'precision', 'float32')
    step = STEPS[args.step](model, optim_wrapper, batch_size, width, height)
    if device.type == 'cuda':
        torch.cuda.reset_peak_memory_stats(device)

    model.train()
    for _ in range(args.warmup):
        step()
    synchronize(device)
    times, cpu_times = [], []
    for _ in range(args.iters):
        start, cpu_start = time.perf_counter(), time.process_time()
        step()
        synchronize(device)
        times.append(time.perf_counter() - start)
        cpu_times.append(time.process_time() - cpu_start)
    train_cuda_peak = torch.cuda.max_memory_allocated(device) if device.type == 'cuda' else None
    profile = profile_step(step, args.iters, device) if args.profile else None

    model.eval()
    batch = make_batch(batch_size, width, height, seed=1)
    inference_autocast = getattr(optim_wrapper, 'autocast', contextlib.nullcontext)
    with torch.no_grad(), inference_autocast():
        model.test_step(batch)
        synchronize(device)
        start = time.perf_counter()
        for _ in range(args.infer_iters):
            model.test_step(batch)
        synchronize(device)
        infer_time = time.perf_counter() - start
    result = dict(
        batch_size=batch_size,
        precision=precision,
        # What the convolution weights really are, whatever the config asked for.
        channels_last=all(
            p.is_contiguous(memory_format=torch.channels_last) for p in model.parameters() if p.dim() == 4),
        seconds_per_iter=float(np.mean(times)),
        seconds_per_iter_median=float(np.median(times)),
        seconds_per_iter_all=[round(t, 4) for t in times],
        # CPU seconds of all this process's threads: a load-independent cross-check on a shared machine.
        process_cpu_seconds_per_iter=float(np.mean(cpu_times)),
        inference_images_per_s=batch_size * args.infer_iters / infer_time,
        peak_rss_gb=peak_rss_bytes() / 1e9)
    if profile:
        result['profile'] = profile
    if device.type == 'cuda':
        result['cuda_peak_train_gb'] = train_cuda_peak / 1e9
        result['cuda_peak_gb'] = torch.cuda.max_memory_allocated(device) / 1e9
    return result


def run_in_worker(args: argparse.Namespace, batch_size: int, step: str) -> dict:
    """Run one batch size of one step in a fresh process (its peak RSS is its own)."""
    argv = [sys.executable, osp.abspath(__file__), '--worker', '--batch-sizes', str(batch_size), '--step', step]
    for name in ('config', 'iters', 'warmup', 'infer_iters', 'device', 'threads'):
        value = getattr(args, name)
        if value is not None:
            argv += [f'--{name.replace("_", "-")}', str(value)]
    if args.input_size:
        argv += ['--input-size', *map(str, args.input_size)]
    if args.amp:
        argv += ['--amp', '--amp-dtype', args.amp_dtype]
    if args.profile:
        argv.append('--profile')
    if args.cfg_options:
        argv += ['--cfg-options', *args.cfg_options]
    completed = subprocess.run(argv, cwd=REPO_ROOT, capture_output=True, text=True)
    if completed.returncode != 0:
        sys.exit(f'benchmark worker for batch size {batch_size} ({step} step) failed:\n{completed.stderr[-4000:]}')
    return json.loads(completed.stdout.strip().splitlines()[-1])


def main() -> None:
    args = parse_args()
    if args.worker:
        print(json.dumps(run_worker(args)))
        return
    if args.step in ('semi', 'semi-sup') and args.config == DEFAULT_CONFIG:
        args.config = DEFAULT_SEMI_CONFIG
    results = []
    for batch_size in args.batch_sizes:
        result = run_in_worker(args, batch_size, args.step)
        if args.step == 'semi':
            reference = run_in_worker(args, batch_size, 'semi-sup')
            result.update(
                supervised_reference=reference,
                semi_over_sup_seconds=result['seconds_per_iter'] / reference['seconds_per_iter'],
                semi_over_sup_process_cpu_seconds=(result['process_cpu_seconds_per_iter'] /
                                                   reference['process_cpu_seconds_per_iter']),
                semi_over_sup_peak_rss=result['peak_rss_gb'] / reference['peak_rss_gb'])
            if 'cuda_peak_train_gb' in result:
                result['semi_over_sup_cuda_peak_train'] = (
                    result['cuda_peak_train_gb'] / reference['cuda_peak_train_gb'])
        results.append(result)
    report = dict(
        benchmark='train_step',
        config=args.config,
        step=args.step,
        amp=args.amp,
        amp_dtype=args.amp_dtype,
        profile=args.profile,
        input_size=args.input_size,
        torch=torch.__version__,
        threads=args.threads or torch.get_num_threads(),
        device=(torch.cuda.get_device_name(0)
                if torch.cuda.is_available() and args.device != 'cpu' else platform.processor() or platform.machine()),
        results=results)
    print_json_report(report, args.out)


if __name__ == '__main__':
    main()
