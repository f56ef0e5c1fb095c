"""FLOPs and parameters of a BEV segmentation config, in total and per part (backbone ... head).

Counts one image at the config's input size (``Resize3D`` of its test pipeline, or ``--shape``) through
``forward_bev`` (image -> BEV logits) with mmengine's jit-based ``FlopAnalyzer`` (fvcore's counter). As in
fvcore, one fused multiply-add counts as one FLOP; operators without a counting rule (listed under
``uncounted_ops``) count zero. A semi-supervised config is measured on its teacher (what evaluation runs).
Prints one JSON document.

Examples:
    python tools/analysis_tools/get_flops.py configs/pon/pon_r50-fpn_8xb4-25e_nus-bevseg.py
    python tools/analysis_tools/get_flops.py configs/bevformer/pon_bevformer-vt_r50-fpn_8xb4-25e_nus-bevseg.py \
        --shape 600 800 --table
"""
import argparse
from typing import Dict, List, Optional, Tuple

import torch
from torch import nn

PARTS = ('backbone', 'neck', 'view_transformer', 'decoder', 'head')


class ImageToBEV(nn.Module):
    """``B x 3 x H x W`` normalised images -> ``B x C x Z x X`` logits, for tracing (fixed K and shape)."""

    def __init__(self, segmentor: nn.Module, cam2img: torch.Tensor, img_shape: Tuple[int, int]) -> None:
        super().__init__()
        self.segmentor = segmentor
        self.register_buffer('cam2img', cam2img)
        self.img_shape = img_shape

    def forward(self, imgs: torch.Tensor) -> torch.Tensor:
        cam2img = self.cam2img.expand(imgs.shape[0], 3, 3)
        return self.segmentor.forward_bev(imgs, cam2img, self.img_shape)['logits']


def complexity(config: str, shape: Optional[Tuple[int, int]] = None, table: bool = False) -> Dict:
    """FLOPs / parameters of the config's (teacher) segmentor for one ``H x W`` image."""
    from mmengine.analysis import FlopAnalyzer, parameter_count
    from mmengine.analysis.print_helper import complexity_stats_table

    from projects.SemiBEVSeg.semibevseg.analysis import (build_config_model, config_input_size,
                                                         scaled_cam_front_intrinsics)

    cfg, model = build_config_model(config)
    segmentor = getattr(model, 'teacher', model)
    if not hasattr(segmentor, 'forward_bev'):
        raise ValueError(f'{config}: {type(segmentor).__name__} has no forward_bev; expected a BEVSegmentor')
    if shape is None:
        width, height = config_input_size(cfg)
    else:
        height, width = shape
    K = scaled_cam_front_intrinsics(width, height)
    wrapper = ImageToBEV(segmentor, torch.as_tensor(K, dtype=torch.float32)[None], (height, width)).eval()
    imgs = torch.randn(1, 3, height, width)
    analyzer = FlopAnalyzer(wrapper, (imgs, ))
    analyzer.unsupported_ops_warnings(False)
    analyzer.uncalled_modules_warnings(False)
    with torch.no_grad():
        total = analyzer.total()
        by_module = analyzer.by_module()
    params = parameter_count(segmentor)
    result = dict(
        config=config,
        model=type(segmentor).__name__,
        input_shape=[height, width],
        flops=total,
        gflops=total / 1e9,
        params=params[''],
        params_m=params[''] / 1e6,
        parts={
            part: dict(gflops=by_module.get(f'segmentor.{part}', 0) / 1e9, params_m=params.get(part, 0) / 1e6)
            for part in PARTS if hasattr(segmentor, part)
        },
        uncounted_ops=dict(analyzer.unsupported_ops()),
        note='1 multiply-add = 1 FLOP (fvcore convention); uncounted_ops count zero')
    if table:
        result['table'] = complexity_stats_table(analyzer, max_depth=3)
    return result


def main(argv: Optional[List[str]] = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('config', help='model config')
    parser.add_argument(
        '--shape',
        type=int,
        nargs=2,
        metavar=('H', 'W'),
        help='input image size (default: the config\'s test pipeline size)')
    parser.add_argument('--table', action='store_true', help='also print the per-module table')
    parser.add_argument('--out', help='also write the JSON here')
    args = parser.parse_args(argv)
    if args.shape and min(args.shape) < 32:
        parser.error(f'--shape {args.shape}: both sides must be at least 32 pixels')
    from projects.SemiBEVSeg.semibevseg.analysis import measure_or_exit
    from projects.SemiBEVSeg.semibevseg.fileio import print_json_report
    shape = tuple(args.shape) if args.shape else None
    result = measure_or_exit('get_flops.py', lambda: complexity(args.config, shape, args.table))
    table = result.pop('table', None)
    print_json_report(result, args.out)
    if table:
        print(table)


if __name__ == '__main__':
    main()
