"""A child of the semi CPU config sized for subprocess tests: the tiny converted world, 200 x 150 input,
no workers, a checkpoint every iteration, no validation during training."""
import os
import textwrap

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
SEMI_CPU_CONFIG = os.path.join(REPO_ROOT, 'configs', 'semibevseg',
                               'semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')


def write_semi_run_config(path: str, converted: dict, max_iters: int, num_val_samples: int = 5) -> str:
    """Write the child config to ``path`` and return it.

    Args:
        path: Config file to write.
        converted: The ``converted_synthetic`` fixture.
        max_iters: Training iterations.
        num_val_samples: Validation / test images (odd, so two ranks need a padded sample).
    """
    labeled = os.path.basename(converted['labeled_info'])
    unlabeled = os.path.basename(converted['unlabeled_info'])
    text = f'''
    _base_ = [{SEMI_CPU_CONFIG!r}]
    data_root = {converted['data_root'] + '/'!r}
    input_size = (200, 150)
    train_pipeline = [dict(step, scale=input_size) if step['type'] == 'Resize3D' else step
                      for step in _base_.train_pipeline]
    test_pipeline = [dict(step, scale=input_size) if step['type'] == 'Resize3D' else step
                     for step in _base_.test_pipeline]
    train_dataloader = dict(
        num_workers=0, persistent_workers=False,
        dataset=dict(datasets=[
            dict(_base_.labeled_dataset, data_root=data_root, ann_file={labeled!r}, pipeline=train_pipeline),
            dict(_base_.unlabeled_dataset, data_root=data_root, ann_file={unlabeled!r},
                 pipeline=train_pipeline)]))
    val_dataloader = None
    val_evaluator = None
    val_cfg = None
    test_dataloader = dict(
        batch_size=1, num_workers=0, persistent_workers=False,
        dataset=dict(data_root=data_root, indices={num_val_samples}, pipeline=test_pipeline))
    train_cfg = dict(max_iters={max_iters}, val_interval={max_iters})
    default_hooks = dict(logger=dict(interval=1), checkpoint=dict(interval=1, save_best=None))
    visualizer = dict(vis_backends=[dict(type='LocalVisBackend')])
    '''
    with open(path, 'w') as handle:
        handle.write(textwrap.dedent(text))
    return path
