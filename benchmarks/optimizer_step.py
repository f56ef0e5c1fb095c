"""Milliseconds per optimiser step on a config's model parameters, per torch implementation of its optimiser.

Builds the config's model, gives every trainable parameter a random gradient, and times ``optimizer.step()``
of the config's optimiser type and learning rate as torch's for-loop, ``foreach`` and ``fused``
implementations, in the order given, each after a few untimed steps (its state then exists). Prints one JSON
document (and writes it with ``--out``). Run it on quiet cores.

Examples:
    python benchmarks/optimizer_step.py --config configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py
    python benchmarks/optimizer_step.py --implementations for-loop fused for-loop fused --threads 2
"""
import argparse
import datetime
import os.path as osp
import platform
import time
from typing import Dict, List

import torch

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..'))
IMPLEMENTATIONS: Dict[str, dict] = {
    'for-loop': dict(foreach=False),
    'foreach': dict(foreach=True),
    'fused': dict(fused=True)
}


def parse_args(argv: List[str] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--config', default='configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')
    parser.add_argument(
        '--implementations', nargs='+', default=['for-loop', 'foreach', 'fused'], choices=sorted(IMPLEMENTATIONS))
    parser.add_argument('--steps', type=int, default=20, help='timed steps per implementation')
    parser.add_argument('--warmup', type=int, default=3, help='untimed steps first')
    parser.add_argument('--threads', type=int, default=None, help='torch CPU threads (default: torch\'s)')
    parser.add_argument('--out', help='also write the JSON here')
    return parser.parse_args(argv)


def optimizer_settings(config) -> dict:
    """The config's optimiser as ``torch.optim`` arguments, without its implementation switches."""
    settings = dict(config.optim_wrapper.optimizer)
    for switch in ('foreach', 'fused'):
        settings.pop(switch, None)
    return settings


def time_steps(parameters: List[torch.nn.Parameter], settings: dict, implementation: str, steps: int,
               warmup: int) -> float:
    """Milliseconds per ``step()`` of a fresh optimiser of ``settings`` in one implementation."""
    arguments = dict(settings)
    optimizer_class = getattr(torch.optim, arguments.pop('type'))
    optimizer = optimizer_class(parameters, **arguments, **IMPLEMENTATIONS[implementation])
    for _ in range(warmup):
        optimizer.step()
    start = time.perf_counter()
    for _ in range(steps):
        optimizer.step()
    return (time.perf_counter() - start) / steps * 1000


def main() -> None:
    args = parse_args()
    from mmdet3d.registry import MODELS
    from mmdet3d.utils import register_all_modules

    import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
    from projects.SemiBEVSeg.semibevseg.engine import load_config
    from projects.SemiBEVSeg.semibevseg.fileio import print_json_report
    if args.threads:
        torch.set_num_threads(args.threads)
    register_all_modules(init_default_scope=True)
    config = load_config(osp.join(REPO_ROOT, args.config))
    model = MODELS.build(config.model)
    parameters = [parameter for parameter in model.parameters() if parameter.requires_grad]
    generator = torch.Generator().manual_seed(0)
    for parameter in parameters:
        parameter.grad = 1e-3 * torch.randn(parameter.shape, generator=generator)
    settings = optimizer_settings(config)
    runs = [
        dict(
            implementation=name, ms_per_step=round(time_steps(parameters, settings, name, args.steps, args.warmup), 2))
        for name in args.implementations
    ]
    print_json_report(
        dict(
            benchmark='optimizer_step',
            date=datetime.date.today().isoformat(),
            machine=platform.processor() or platform.machine(),
            torch=torch.__version__,
            threads=torch.get_num_threads(),
            config=args.config,
            optimizer=settings,
            parameter_tensors=len(parameters),
            parameters_millions=round(sum(parameter.numel() for parameter in parameters) / 1e6, 3),
            runs=runs), args.out)


if __name__ == '__main__':
    main()
