"""BEV prediction for camera images: a panel of the image, the predicted map and per-class probabilities.

The image goes through the config's test pipeline (without the label loader), so it is resized exactly as
in evaluation and its intrinsics K are scaled with it. Cells outside the camera's horizontal field of view
are drawn black. A semi-supervised config predicts with its teacher unless ``--branch student``.

IMAGE may be a folder: every .jpg / .jpeg / .png / .bmp in it (sorted) is predicted and ``--out`` is then a
folder receiving ``<image stem>.png`` (``--save-probs`` a folder of ``<image stem>.npz``). Intrinsics for a
folder: ``--intrinsics`` (one K for all), ``--calib FILE`` (one K for all, or a JSON object mapping each image
file name to its K), or ``--calib DIR`` (one calibration file per image, ``<image stem>.json`` or ``.txt``).
Every image and its K are checked before the first prediction, so bad input writes nothing.

Examples:
    python tools/demo.py photo.jpg --intrinsics 1266.4 1266.4 816.3 491.5 CONFIG CHECKPOINT --out bev.png
    python tools/demo.py photo.jpg --calib calib.json CONFIG CHECKPOINT --out bev.png
    python tools/demo.py --nuscenes-root data/nuscenes --version v1.0-mini --token SAMPLE_DATA_TOKEN \
        CONFIG CHECKPOINT --out bev.png
    python tools/demo.py photos/ --calib calib/ CONFIG CHECKPOINT --out panels/
"""
import argparse
import io
import json
import os
import os.path as osp
import sys
from typing import Dict, List, Optional, Tuple

import numpy as np


class DemoInputError(ValueError):
    """Bad input to the demo; the message names the file, argument or value."""


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description='BEV segmentation of one camera image',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__)
    parser.add_argument('image', nargs='?', help='camera image or folder of images (not used with --token)')
    parser.add_argument('config', help='model config file')
    parser.add_argument('checkpoint', help='checkpoint trained with that config')
    parser.add_argument('--out', required=True, help='output panel (.png); a folder when IMAGE is a folder')
    camera = parser.add_mutually_exclusive_group()
    camera.add_argument(
        '--intrinsics',
        nargs=4,
        type=float,
        metavar=('FX', 'FY', 'CX', 'CY'),
        help='pinhole intrinsics of IMAGE at its own resolution, in pixels')
    camera.add_argument(
        '--calib',
        help='file with the 3 x 3 K of IMAGE: JSON (a 3 x 3 list or a dict with '
        'cam2img / camera_intrinsic / K) or text with 9 numbers (3 x 3) or 12 (3 x 4 P)')
    parser.add_argument('--nuscenes-root', help='nuScenes dataroot (token mode)')
    parser.add_argument('--version', default='v1.0-trainval', help='nuScenes version (token mode)')
    parser.add_argument('--token', help='camera sample_data token (token mode)')
    parser.add_argument(
        '--branch',
        choices=['teacher', 'student'],
        default=None,
        help='branch of a semi-supervised model (default: its semi_test_cfg.predict_on)')
    parser.add_argument('--device', default='cpu', help='torch device, e.g. cpu or cuda:0')
    parser.add_argument(
        '--save-probs',
        help='also write the probabilities (14 x Z x X float16) to this .npz '
        '(a folder when IMAGE is a folder)')
    return parser.parse_intermixed_args(argv)


# ------------------------------------------------------------------------------------------------ inputs
def check_positive_intrinsics(values, source: str) -> np.ndarray:
    """``(fx, fy, cx, cy)`` -> 3 x 3 K, refusing values that are not finite and positive."""
    names = ('fx', 'fy', 'cx', 'cy')
    for name, value in zip(names, values):
        if not np.isfinite(value) or value <= 0:
            raise DemoInputError(f'{source}: intrinsics must be finite and positive, got {name}={value}')
    fx, fy, cx, cy = (float(v) for v in values)
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def read_calibration(path: str) -> np.ndarray:
    """3 x 3 K from a calibration file (formats: see ``--calib``)."""
    if not osp.isfile(path):
        raise DemoInputError(f'calibration file not found: {path!r}')
    with open(path) as handle:
        text = handle.read()
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        try:
            data = [float(value) for value in text.replace(',', ' ').split()]
        except ValueError as error:
            raise DemoInputError(f'calibration file {path!r} is neither JSON nor whitespace-separated '
                                 f'numbers: {error}') from None
    if isinstance(data, dict):
        key = next((k for k in ('cam2img', 'camera_intrinsic', 'K') if k in data), None)
        if key is None:
            raise DemoInputError(f'calibration file {path!r} has none of the keys cam2img, camera_intrinsic, K')
        data = data[key]
    matrix = np.asarray(data, dtype=np.float64)
    if matrix.size == 12:
        matrix = matrix.reshape(3, 4)[:, :3]
    elif matrix.size == 9:
        matrix = matrix.reshape(3, 3)
    else:
        raise DemoInputError(f'calibration file {path!r} holds {matrix.size} numbers; expected 9 (3 x 3 K) '
                             'or 12 (3 x 4 projection)')
    return check_positive_intrinsics((matrix[0, 0], matrix[1, 1], matrix[0, 2], matrix[1, 2]), path)


def nuscenes_camera(root: str, version: str, token: str) -> Tuple[str, np.ndarray, Optional[str]]:
    """Image path, K and (when converted) the BEV label path of a camera ``sample_data`` token."""
    from nuscenes.nuscenes import NuScenes
    if not osp.isdir(osp.join(root, version)):
        raise DemoInputError(f'--nuscenes-root {root!r} has no {version!r} table folder')
    nusc = NuScenes(version=version, dataroot=root, verbose=False)
    try:
        record = nusc.get('sample_data', token)
    except KeyError:
        raise DemoInputError(f'--token {token!r} is not a sample_data token of {root!r} {version}') from None
    sensor = nusc.get('calibrated_sensor', record['calibrated_sensor_token'])
    if not sensor.get('camera_intrinsic'):
        raise DemoInputError(f'--token {token!r} is a {record["channel"]} record, not a camera image')
    from projects.SemiBEVSeg.semibevseg.datasets.converters import LABEL_DIR_NAME
    label_path = osp.join(root, LABEL_DIR_NAME, f'{token}.png')
    return (osp.join(root,
                     record['filename']), np.asarray(sensor['camera_intrinsic'],
                                                     dtype=np.float64), label_path if osp.isfile(label_path) else None)


def resolve_camera(args: argparse.Namespace) -> Tuple[str, np.ndarray, Optional[str]]:
    """Image path, original K and optional label path from either mode's arguments."""
    if args.token or args.nuscenes_root:
        if not (args.token and args.nuscenes_root):
            raise DemoInputError('token mode needs both --nuscenes-root and --token')
        if args.image or args.intrinsics or args.calib:
            raise DemoInputError('token mode takes the image and K from nuScenes: drop IMAGE, --intrinsics and '
                                 '--calib')
        image_path, K, label_path = nuscenes_camera(args.nuscenes_root, args.version, args.token)
    else:
        if not args.image:
            raise DemoInputError('give IMAGE with --intrinsics or --calib, or --nuscenes-root with --token')
        if args.intrinsics is None and args.calib is None:
            raise DemoInputError(f'IMAGE {args.image!r} needs its intrinsics: --intrinsics FX FY CX CY or '
                                 '--calib FILE')
        image_path, label_path = args.image, None
        K = (
            check_positive_intrinsics(args.intrinsics, '--intrinsics')
            if args.intrinsics is not None else read_calibration(args.calib))
    if not osp.isfile(image_path):
        raise DemoInputError(f'image file not found: {image_path!r}')
    return image_path, K, label_path


IMAGE_SUFFIXES = ('.jpg', '.jpeg', '.png', '.bmp')
CALIB_SUFFIXES = ('.json', '.txt')
SINGLE_K_KEYS = ('cam2img', 'camera_intrinsic', 'K')


def folder_images(folder: str) -> List[str]:
    """The images of a folder, sorted; refuses a folder without any."""
    images = sorted(
        osp.join(folder, name) for name in os.listdir(folder)
        if name.lower().endswith(IMAGE_SUFFIXES) and osp.isfile(osp.join(folder, name)))
    if not images:
        raise DemoInputError(f'image folder {folder!r} holds no image ({", ".join(IMAGE_SUFFIXES)})')
    return images


def folder_intrinsics(args: argparse.Namespace, images: List[str]) -> List[np.ndarray]:
    """One K per image of a folder, from ``--intrinsics``, a shared / mapping ``--calib`` file or a calib folder.

    Raises:
        DemoInputError: naming the image whose K is missing or wrong, and where it was looked for.
    """
    if args.intrinsics is not None:
        return [check_positive_intrinsics(args.intrinsics, '--intrinsics')] * len(images)
    if args.calib is None:
        raise DemoInputError(f'the images of {args.image!r} need intrinsics: --intrinsics FX FY CX CY, --calib '
                             'FILE or --calib DIR (one <image stem>.json / .txt per image)')
    if osp.isdir(args.calib):
        matrices = []
        for image in images:
            stem = osp.splitext(osp.basename(image))[0]
            found = [
                osp.join(args.calib, stem + suffix) for suffix in CALIB_SUFFIXES
                if osp.isfile(osp.join(args.calib, stem + suffix))
            ]
            if not found:
                raise DemoInputError(f'no calibration for image {image!r}: expected {stem}.json or {stem}.txt in '
                                     f'--calib folder {args.calib!r}')
            matrices.append(read_calibration(found[0]))
        return matrices
    if not osp.isfile(args.calib):
        raise DemoInputError(f'calibration file not found: {args.calib!r}')
    try:
        with open(args.calib) as handle:
            data = json.load(handle)
    except json.JSONDecodeError:
        data = None
    if isinstance(data, dict) and not any(key in data for key in SINGLE_K_KEYS):
        matrices = []  # a mapping: image file name (or stem) -> K
        for image in images:
            name = osp.basename(image)
            entry = data.get(name, data.get(osp.splitext(name)[0]))
            if entry is None:
                raise DemoInputError(f'calibration file {args.calib!r} has no entry for image {name!r}')
            matrix = np.asarray(
                entry.get('cam2img', entry.get('K')) if isinstance(entry, dict) else entry, dtype=np.float64)
            if matrix.shape != (3, 3):
                raise DemoInputError(f'calibration file {args.calib!r}: the entry of {name!r} is not a 3 x 3 K')
            matrices.append(
                check_positive_intrinsics((matrix[0, 0], matrix[1, 1], matrix[0, 2], matrix[1, 2]),
                                          f'{args.calib} [{name}]'))
        return matrices
    return [read_calibration(args.calib)] * len(images)


def check_output_folder(path: Optional[str], flag: str) -> None:
    """``path`` must be (or become) a writable folder."""
    if path is None:
        return
    from projects.SemiBEVSeg.semibevseg.visualization import ensure_writable_dir
    try:
        ensure_writable_dir(path, flag)
    except OSError as error:
        raise DemoInputError(str(error)) from None


# ------------------------------------------------------------------------------------------------- model
def build_model(config_path: str, checkpoint_path: str, device: str, branch: Optional[str]):
    """The config's model with the checkpoint's weights (strict: every key and shape must match)."""
    from mmdet3d.registry import MODELS
    from mmengine.registry import init_default_scope
    from mmengine.runner.checkpoint import _load_checkpoint, _load_checkpoint_to_model

    from projects.SemiBEVSeg.semibevseg.engine import load_config

    try:
        cfg = load_config(config_path)
    except FileNotFoundError as error:
        raise DemoInputError(error.args[0]) from None
    if not osp.isfile(checkpoint_path):
        raise DemoInputError(f'checkpoint file not found: {checkpoint_path!r}')
    init_default_scope(cfg.get('default_scope', 'mmdet3d'))
    import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the project's modules)
    model = MODELS.build(cfg.model)
    try:
        checkpoint = _load_checkpoint(checkpoint_path, map_location='cpu')
    except Exception as error:  # torch raises several types for a corrupt or foreign file
        raise DemoInputError(f'checkpoint {checkpoint_path!r} cannot be read: {error}') from None
    state_dict = checkpoint.get('state_dict', checkpoint) if isinstance(checkpoint, dict) else None
    if not isinstance(state_dict, dict):
        raise DemoInputError(f'checkpoint {checkpoint_path!r} holds no state_dict')
    check_state_dict(model, state_dict, config_path, checkpoint_path)
    _load_checkpoint_to_model(model, checkpoint, strict=True)
    if branch is not None:
        if not hasattr(model, 'semi_test_cfg'):
            raise DemoInputError(f'--branch {branch} needs a semi-supervised config; {config_path!r} builds a '
                                 f'{type(model).__name__}')
        model.semi_test_cfg['predict_on'] = branch
    return cfg, model.to(device).eval()


def check_state_dict(model, state_dict: Dict, config_path: str, checkpoint_path: str) -> None:
    """Refuse a ``state_dict`` that does not load strictly into ``model``: one message naming config, file, keys.

    The entries the checkpoint cannot fill are those of the checkpoint-compatibility hook
    (``checkpoint_mismatches``); the demo loads strictly, so checkpoint entries of no model entry (a leading
    ``module.`` aside) are refused too.
    """
    from projects.SemiBEVSeg.semibevseg.engine import checkpoint_mismatches

    def examples(keys) -> str:
        keys = sorted(keys)
        return ', '.join(keys[:4]) + (f' (+{len(keys) - 4} more)' if len(keys) > 4 else '')

    model_state = model.state_dict()
    missing, wrong_shape = checkpoint_mismatches(model_state, state_dict)
    unexpected = {key[len('module.'):] if key.startswith('module.') else key for key in state_dict} - set(model_state)
    problems = []
    if wrong_shape:
        problems.append(f'{len(wrong_shape)} tensors of different shape, e.g. {wrong_shape[0]}')
    if missing:
        problems.append(f'{len(missing)} weights missing: {examples(missing)}')
    if unexpected:
        problems.append(f'{len(unexpected)} unexpected weights: {examples(unexpected)}')
    if problems:
        raise DemoInputError(f'checkpoint {checkpoint_path!r} does not fit the model of config {config_path!r} '
                             f'(a checkpoint of another config?): ' + '; '.join(problems))


def prepare_inputs(cfg, image_path: str, K: np.ndarray) -> Dict:
    """Run the config's test pipeline (label loading removed) on the image -> one-sample model batch."""
    from mmcv.transforms import Compose
    from mmengine.dataset import pseudo_collate

    pipeline_cfg = [step for step in cfg.test_dataloader.dataset.pipeline if step['type'] != 'LoadBEVLabel']
    results = dict(
        img_path=image_path,
        cam2img=K.tolist(),
        sample_data_token=osp.splitext(osp.basename(image_path))[0],
        is_labeled=False)
    try:
        packed = Compose(pipeline_cfg)(results)
    except (ValueError, FileNotFoundError) as error:
        raise DemoInputError(str(error)) from None
    return pseudo_collate([packed])


def predict(model, batch: Dict):
    """The predicted ``Det3DDataSample`` (``pred_bev_seg.probs`` / ``.label``)."""
    import torch
    with torch.no_grad():
        return model.test_step(batch)[0]


def field_of_view(cfg, K: np.ndarray, width: int) -> np.ndarray:
    """``Z x X`` mask of label cells whose centre projects inside ``[0, W]`` horizontally (continuous pixels)."""
    from projects.SemiBEVSeg.semibevseg.structures import BEVGrid, bev_plane_points, field_of_view_mask
    grid = BEVGrid(**(cfg.get('bev_grid') or {}))
    return field_of_view_mask(K, bev_plane_points(*grid.cell_centres()), width)


def render(cfg, model, batch: Dict, image_path: str, label_path: Optional[str]):
    """Predict one prepared batch -> (panel RGB, probabilities, K of the network input, predicted classes)."""
    import cv2

    from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES, decode_bev_label
    from projects.SemiBEVSeg.semibevseg.visualization import draw_bev_panel

    sample = predict(model, batch)
    input_K = np.asarray(sample.metainfo['cam2img'], dtype=np.float64)
    input_height, input_width = sample.metainfo['img_shape'][:2]
    image = batch['inputs']['img'][0].numpy().transpose(1, 2, 0)[..., ::-1]  # network input, BGR -> RGB
    gt_labels = gt_valid = None
    if label_path is not None:
        gt_labels, gt_valid = decode_bev_label(cv2.imread(label_path, cv2.IMREAD_UNCHANGED))
    probs = sample.pred_bev_seg.probs.cpu().numpy()
    panel = draw_bev_panel(
        np.ascontiguousarray(image),
        sample.pred_bev_seg.label,
        pred_probs=probs,
        gt_labels=gt_labels,
        gt_valid=gt_valid,
        pred_valid=field_of_view(cfg, input_K, input_width),
        class_names=BEV_CLASSES,
        title=f'{osp.basename(image_path)}  (input {input_width} x {input_height})')
    present = [name for name, mask in zip(BEV_CLASSES, sample.pred_bev_seg.label.cpu().numpy()) if mask.any()]
    return panel, probs, input_K, present


def write_outputs(panel: np.ndarray, probs: np.ndarray, input_K: np.ndarray, out: str,
                  probs_out: Optional[str]) -> None:
    """The panel PNG (and the probabilities .npz), each written atomically."""
    from projects.SemiBEVSeg.semibevseg.fileio import write_bytes_atomic, write_image_atomic

    write_image_atomic(out, panel, rgb=True)
    if probs_out:
        archive = io.BytesIO()
        np.savez_compressed(archive, probs=probs.astype(np.float16), cam2img=input_K)
        write_bytes_atomic(probs_out, archive.getvalue())


def run_folder(args: argparse.Namespace) -> None:
    """Folder mode: check every image and K, then predict and write one panel per image."""
    try:
        if args.token or args.nuscenes_root:
            raise DemoInputError('a folder of images takes no --nuscenes-root / --token')
        images = folder_images(args.image)
        matrices = folder_intrinsics(args, images)
        for flag, path in (('--out', args.out), ('--save-probs', args.save_probs)):
            if path is not None and osp.exists(path) and not osp.isdir(path):
                raise DemoInputError(f'{flag} {path!r} must be a folder when IMAGE is a folder')
        cfg, model = build_model(args.config, args.checkpoint, args.device, args.branch)
        batches = [prepare_inputs(cfg, image, K) for image, K in zip(images, matrices)]
        # Only now, with every input checked, may the output folders appear.
        check_output_folder(args.out, '--out')
        check_output_folder(args.save_probs, '--save-probs')
    except DemoInputError as error:
        sys.exit(f'demo.py: error: {error}')
    for image, batch in zip(images, batches):
        stem = osp.splitext(osp.basename(image))[0]
        panel, probs, input_K, present = render(cfg, model, batch, image, None)
        out = osp.join(args.out, f'{stem}.png')
        write_outputs(panel, probs, input_K, out, osp.join(args.save_probs, f'{stem}.npz') if args.save_probs else None)
        print(f'wrote {out}: predicted classes {", ".join(present) or "none"}')


def main(argv=None) -> None:
    args = parse_args(argv)
    if args.image and osp.isdir(args.image):
        run_folder(args)
        return
    try:
        if not args.out.lower().endswith('.png'):
            raise DemoInputError(f'--out {args.out!r} must be a .png file')
        if args.save_probs and not args.save_probs.endswith('.npz'):
            raise DemoInputError(f'--save-probs {args.save_probs!r} must be a .npz file')
        image_path, K, label_path = resolve_camera(args)
        cfg, model = build_model(args.config, args.checkpoint, args.device, args.branch)
        batch = prepare_inputs(cfg, image_path, K)
    except DemoInputError as error:
        sys.exit(f'demo.py: error: {error}')
    panel, probs, input_K, present = render(cfg, model, batch, image_path, label_path)
    write_outputs(panel, probs, input_K, args.out, args.save_probs)
    print(f'wrote {args.out}: predicted classes {", ".join(present) or "none"}')


if __name__ == '__main__':
    main()
