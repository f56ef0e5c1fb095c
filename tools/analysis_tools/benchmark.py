"""Inference speed of a BEV segmentation config: images per second through the model's ``test_step``.

Times the whole prediction of a batch (data preprocessor, forward, sigmoid and threshold) on random images
of the config's input size with nuScenes CAM_FRONT intrinsics scaled to it, after warm-up iterations. The
weights come from ``--checkpoint`` or random initialisation (speed does not depend on them). A
semi-supervised config predicts with one branch (its teacher), as in evaluation. Prints one JSON document.

Examples:
    python tools/analysis_tools/benchmark.py configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py
    python tools/analysis_tools/benchmark.py configs/pon/pon_r50-fpn_8xb4-25e_nus-bevseg.py \
        --checkpoint work_dirs/pon/iter_131300.pth --device cuda --amp --batch-size 8 --out speed.json
"""
import argparse
import platform
import time
from typing import Dict, List, Optional

import numpy as np


def parse_args(argv: Optional[List[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('config', help='model config')
    parser.add_argument('--checkpoint', help='weights to load (default: random initialisation)')
    parser.add_argument('--batch-size', type=int, default=1)
    parser.add_argument('--num-iters', type=int, default=10, help='timed batches')
    parser.add_argument('--warmup', type=int, default=2, help='untimed batches first')
    parser.add_argument('--device', default='cpu', help='cpu, cuda or cuda:N')
    parser.add_argument('--amp', action='store_true', help='float16 autocast (CUDA only)')
    parser.add_argument('--threads', type=int, help='torch CPU threads (default: torch\'s choice)')
    parser.add_argument('--out', help='also write the JSON here')
    args = parser.parse_args(argv)
    if args.batch_size < 1 or args.num_iters < 1 or args.warmup < 0:
        parser.error('need --batch-size >= 1, --num-iters >= 1, --warmup >= 0')
    return args


def random_batch(width: int, height: int, batch_size: int, seed: int = 0) -> Dict:
    """A collated batch as the dataloader gives it: uint8 images and samples with ``cam2img``."""
    import torch
    from mmdet3d.structures import Det3DDataSample

    from projects.SemiBEVSeg.semibevseg.analysis import scaled_cam_front_intrinsics

    generator = torch.Generator().manual_seed(seed)
    K = scaled_cam_front_intrinsics(width, height)
    images, samples = [], []
    for _ in range(batch_size):
        images.append(torch.randint(0, 256, (3, height, width), dtype=torch.uint8, generator=generator))
        samples.append(
            Det3DDataSample(metainfo=dict(cam2img=K.tolist(), img_shape=(height, width), ori_shape=(height, width))))
    return dict(inputs=dict(img=images), data_samples=samples)


def benchmark(args: argparse.Namespace) -> Dict:
    import torch

    from projects.SemiBEVSeg.semibevseg.analysis import build_config_model, config_input_size
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.amp and not args.device.startswith('cuda'):
        raise ValueError('--amp needs a CUDA device')
    cfg, model = build_config_model(args.config, args.checkpoint, args.device)
    width, height = config_input_size(cfg)
    batch = random_batch(width, height, args.batch_size)
    cuda = args.device.startswith('cuda')

    def step() -> float:
        if cuda:
            torch.cuda.synchronize()
        start = time.perf_counter()
        with torch.no_grad(), torch.autocast('cuda', dtype=torch.float16, enabled=args.amp):
            model.test_step(batch)
        if cuda:
            torch.cuda.synchronize()
        return time.perf_counter() - start

    for _ in range(args.warmup):
        step()
    if cuda:
        torch.cuda.reset_peak_memory_stats()
    times = np.array([step() for _ in range(args.num_iters)])
    result = dict(
        config=args.config,
        checkpoint=args.checkpoint or 'random init',
        model=type(model).__name__,
        device=(torch.cuda.get_device_name(args.device)
                if cuda else f'cpu ({platform.processor() or platform.machine()})'),
        torch=torch.__version__,
        threads=torch.get_num_threads(),
        amp=args.amp,
        batch_size=args.batch_size,
        input_size=[width, height],
        num_iters=args.num_iters,
        warmup=args.warmup,
        images_per_s=float(args.batch_size * args.num_iters / times.sum()),
        batch_latency_ms=dict(
            mean=float(1e3 * times.mean()),
            median=float(1e3 * np.median(times)),
            p90=float(1e3 * np.percentile(times, 90))))
    if cuda:
        result['peak_cuda_memory_mb'] = torch.cuda.max_memory_allocated() / 2**20
    return result


def main(argv: Optional[List[str]] = None) -> None:
    args = parse_args(argv)
    from projects.SemiBEVSeg.semibevseg.analysis import measure_or_exit
    from projects.SemiBEVSeg.semibevseg.fileio import print_json_report
    print_json_report(measure_or_exit('benchmark.py', lambda: benchmark(args)), args.out)


if __name__ == '__main__':
    main()
