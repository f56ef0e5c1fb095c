"""Gradient norm of every loss term on a config's training batches: how much the unlabeled terms act.

Builds the config's model (with a checkpoint's weights, e.g. a run's ``iter_<N>.pth``, teacher included)
and its training dataloader, and for each of ``--batches`` batches computes every loss term's value and
the L2 norm of its gradient with respect to the trained network's parameters (the student of a Mean
Teacher), without an optimiser step. Prints one JSON document: per batch and averaged, each term's
``ratio_to_supervised`` (its gradient norm over that of the supervised loss). Runs in float32.

With ``--autocast bfloat16`` it also measures, per batch, how much of the unlabeled terms' gradient survives
a training backward pass under bfloat16 autocast (``autocast``: relative error and cosine of the contribution
that arrives, against its float32 value); bfloat16 rounds every weight gradient to an 8-bit mantissa.

Example (the protocol's Semi-BEVseg run at 10 %, seed 0, at iteration 800):
    python tools/analysis_tools/loss_gradients.py \
        configs/experiments/protocol/semibevseg_pon_r18-fpn_1xb2-protocol_semi-0.1-synthetic-3way.py \
        --checkpoint results/protocol/semibevseg_0.1_seed0/iter_800.pth --batches 8 --autocast bfloat16
"""
import argparse
from typing import List, Optional


def parse_args(argv: Optional[List[str]] = None) -> argparse.Namespace:
    from mmengine.config import DictAction
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('config', help='training config')
    parser.add_argument('--checkpoint', help='weights to measure at (default: the config\'s initialisation)')
    parser.add_argument('--batches', type=int, default=4, help='training batches to average over (default: 4)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the dataloader and augmentations')
    parser.add_argument('--cfg-options', nargs='+', action=DictAction, help='key=value config overrides')
    parser.add_argument(
        '--autocast',
        choices=['bfloat16', 'float16'],
        help='also measure how much of the unlabeled gradient survives a backward pass under this autocast '
        '(bfloat16 on the CPU: emulated, slowly, where it has no AMX / AVX512-BF16; float16: CUDA only)')
    parser.add_argument('--out', help='also write the JSON here')
    args = parser.parse_args(argv)
    if args.batches < 1:
        parser.error(f'--batches must be at least 1, got {args.batches}')
    return args


def measure(args: argparse.Namespace) -> dict:
    """The JSON document: the setting, each batch's terms and their means."""
    import torch
    from mmengine.runner import Runner
    from mmengine.runner.utils import set_random_seed

    from projects.SemiBEVSeg.semibevseg.analysis import (build_config_model, loss_gradient_norms, mean_over_batches,
                                                         unlabeled_gradient_under_autocast)

    set_random_seed(args.seed)
    cfg, model = build_config_model(args.config, args.checkpoint, cfg_options=args.cfg_options)
    model.train()
    loader_cfg = dict(cfg.train_dataloader, persistent_workers=False)
    per_batch, autocast = [], []
    for batch in Runner.build_dataloader(loader_cfg, seed=args.seed):
        per_batch.append(loss_gradient_norms(model, batch))
        if args.autocast:
            autocast.append(unlabeled_gradient_under_autocast(model, batch, getattr(torch, args.autocast)))
        if len(per_batch) == args.batches:
            break
    report = dict(
        config=args.config,
        checkpoint=args.checkpoint,
        seed=args.seed,
        batches=len(per_batch),
        batch_size=cfg.train_dataloader.batch_size,
        precision='float32',
        threads=torch.get_num_threads(),
        mean=mean_over_batches(per_batch),
        per_batch=per_batch)
    if args.autocast:
        report['autocast'] = dict(
            dtype=args.autocast,
            mean={key: sum(entry[key] for entry in autocast) / len(autocast)
                  for key in autocast[0]},
            per_batch=autocast)
    return report


def main(argv: Optional[List[str]] = None) -> None:
    args = parse_args(argv)
    from projects.SemiBEVSeg.semibevseg.analysis import measure_or_exit
    from projects.SemiBEVSeg.semibevseg.fileio import print_json_report
    print_json_report(measure_or_exit('loss_gradients.py', lambda: measure(args)), args.out)


if __name__ == '__main__':
    main()
