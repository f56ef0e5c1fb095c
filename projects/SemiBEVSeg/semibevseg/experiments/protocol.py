"""The Semi-BEVseg protocol: a grid of runs (method x label ratio x seed), trained and tested run by run.

Every run has its own work dir ``<protocol dir>/<method>_<ratio>_seed<k>/`` and goes through three states:

- *new* / *started*: nothing or no checkpoint yet: trained from iteration 0 (a started run that was stopped
  before its first checkpoint has nothing to resume, and that is said in the log);
- *partial*: a checkpoint exists but not the final one: training resumes from the last checkpoint
  (mmengine ``resume``: weights, teacher, optimiser, iteration and sampler position);
- *trained*: the final checkpoint exists: only the tests are (re)done;
- *finished*: ``test_metrics.json``, written atomically as the very last step, exists: skipped.

A run records the fingerprint of its resolved config (``protocol_run.json``); a work dir that holds a run of
another config (other iterations, world, seed ...) is refused instead of being resumed or mixed with it. It
also records the precision it trains in (``optim_wrapper.dtype='auto'`` resolves per machine): a run is
never continued in another precision than it started in, and the report pairs runs of one precision only.
Model selection uses the validation scenes only (``save_best``); both the final and the best-on-validation
checkpoints are then tested on the test scenes, which nothing is selected on.
"""
import copy
import gc
import glob
import hashlib
import json
import math
import os.path as osp
import re
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from mmengine.config import Config

from ..datasets.converters import label_ratio_name
from ..datasets.info_files import load_info_file
from ..engine.config_loading import load_config, runner_config_keys
from ..fileio import write_json_atomic
from .config_derivation import evenly_spaced_subset, replace_data_roots, shorten_schedule
from .paper_reference import COMPONENTS
from .run_precision import RUN_RECORD, recorded_precision, training_precision
from .training_curves import load_scalars, supervised_loss

PROTOCOL_CONFIG_DIR = osp.join('configs', 'experiments', 'protocol')
RESULT_FILE = 'test_metrics.json'
DEFAULT_RATIOS = (0.05, 0.1)
DEFAULT_SEEDS = (0, 1, 2)
BASELINE_METHOD = 'sup-only'
LOADERS = ('train_dataloader', 'val_dataloader', 'test_dataloader')


@dataclass(frozen=True)
class ProtocolMethod:
    """One method of the grid.

    Attributes:
        name: Method name on the command line and in the results.
        config: Config file name under ``configs/experiments/protocol/`` with ``{ratio}`` for the label ratio
            (``label_ratio_name``: 0.05 -> ``0.05``, 0.1 -> ``0.1``).
        description: One line for the report.
        evaluated: Which network the numbers are of (``'network'``, ``'teacher'``, or ``'EMA'``: an average of
            the network's weights, mmengine's ``EMAHook``).
        val_metric: The validation key that selects the best checkpoint and draws the curve.
        components: What it trains with, of ``paper_reference.COMPONENTS`` (L_sup, L_sc, L_fc, CR).
        in_paper: Whether the paper's component ablation has it (its row: ``components``); ``False`` for a
            method beyond the paper that shares a row's components.
        control: The method of the grid it differs from by one step (``None``: none), so that its paired
            difference to it measures what that step adds.
        step: That step, in a few words, for the report.
    """

    name: str
    config: str
    description: str
    evaluated: str = 'network'
    val_metric: str = 'mIoU'
    components: Tuple[str, ...] = ('L_sup', )
    in_paper: bool = True
    control: Optional[str] = None
    step: str = ''

    def __post_init__(self) -> None:
        unknown = [component for component in self.components if component not in COMPONENTS]
        if unknown:
            raise ValueError(f'method {self.name!r}: unknown components {unknown}; known: {list(COMPONENTS)}')
        if bool(self.control) != bool(self.step):
            raise ValueError(f'method {self.name!r}: a control needs the step that separates them, and a step '
                             f'its control (control={self.control!r}, step={self.step!r})')

    def config_path(self, ratio: float, config_root: str) -> str:
        """The method's config for ``ratio`` under the repository root ``config_root``."""
        return osp.join(config_root, PROTOCOL_CONFIG_DIR, self.config.format(ratio=label_ratio_name(ratio)))


# The grid's methods, name -> config; a method is one entry here plus its configs (one per label ratio).
# The Mean-Teacher methods are evaluated, and their best checkpoint selected, on the teacher.
_ON_THE_TEACHER = dict(evaluated='teacher', val_metric='teacher/mIoU')

PROTOCOL_METHODS: Dict[str, ProtocolMethod] = {
    method.name: method
    for method in (
        ProtocolMethod(
            name='sup-only',
            config='sup-only_pon_r18-fpn_1xb2-protocol_sup-{ratio}-synthetic-3way.py',
            description='PON on the labeled subset only'),
        ProtocolMethod(
            name='sup-only-cr',
            config='sup-only-cr_pon_r18-fpn_1xb2-protocol_sup-{ratio}-synthetic-3way.py',
            description='sup-only + conjoint rotation on the labeled images',
            components=('L_sup', 'CR'),
            control='sup-only',
            step='conjoint rotation'),
        ProtocolMethod(
            name='sup-only-cr-ema',
            config='sup-only-cr-ema_pon_r18-fpn_1xb2-protocol_sup-{ratio}-synthetic-3way.py',
            description='sup-only + CR evaluated on an EMA of its weights, ramped as the teacher (a control: the '
            'teacher without unlabeled images)',
            evaluated='EMA',
            components=('L_sup', 'CR'),
            in_paper=False,
            control='sup-only-cr',
            step="the teacher's weight averaging, no unlabeled image"),
        ProtocolMethod(
            name='mean-teacher',
            config='mean-teacher_pon_r18-fpn_1xb2-protocol_semi-{ratio}-synthetic-3way.py',
            description='Mean Teacher: L_sc under the flip, no L_fc, no CR',
            **_ON_THE_TEACHER,
            components=('L_sup', 'L_sc'),
            control='sup-only',
            step='unlabeled images through L_sc, and the teacher'),
        ProtocolMethod(
            name='semibevseg',
            config='semibevseg_pon_r18-fpn_1xb2-protocol_semi-{ratio}-synthetic-3way.py',
            description='Semi-BEVseg: L_sc + L_fc under the flip + conjoint rotation',
            **_ON_THE_TEACHER,
            components=('L_sup', 'L_sc', 'L_fc', 'CR'),
            control='sup-only-cr-ema',
            step="unlabeled images through L_sc + L_fc, the paper's weights"),
        ProtocolMethod(
            name='semibevseg-normalised',
            config='semibevseg-normalised_pon_r18-fpn_1xb2-protocol_semi-{ratio}-synthetic-3way.py',
            description='Semi-BEVseg, consistency weights matched to the supervised gradient (beyond the paper)',
            **_ON_THE_TEACHER,
            components=('L_sup', 'L_sc', 'L_fc', 'CR'),
            in_paper=False,
            control='sup-only-cr-ema',
            step='unlabeled images through L_sc + L_fc, normalised weights'),
    )
}
DEFAULT_METHODS = list(PROTOCOL_METHODS)


class ProtocolError(ValueError):
    """Bad input to the protocol (unknown method, missing world or split, ...); the message names it."""


@dataclass(frozen=True)
class ProtocolRun:
    """One cell of the grid: a method at a label ratio with a seed."""

    method: ProtocolMethod
    ratio: float
    seed: int

    @property
    def name(self) -> str:
        """``<method>_<ratio>_seed<k>``, the run's work-dir name."""
        return f'{self.method.name}_{label_ratio_name(self.ratio)}_seed{self.seed}'


@dataclass
class RunOverrides:
    """What the runner changes in a method's config (``None``: the config's value).

    Attributes:
        data_root: The world to train and test on.
        max_iters: Shorter (or longer) schedule; lr steps and EMA horizon scale with it.
        val_interval: Validation / checkpoint interval with ``max_iters``.
        num_workers: Dataloader workers of every loader.
        val_samples: Validate on this many images spread over the validation split.
        test_samples: Test on this many images spread over the test split (default: all).
    """

    data_root: Optional[str] = None
    max_iters: Optional[int] = None
    val_interval: Optional[int] = None
    num_workers: Optional[int] = None
    val_samples: Optional[int] = None
    test_samples: Optional[int] = None


def build_grid(methods: Sequence[str],
               ratios: Sequence[float],
               seeds: Sequence[int],
               config_root: str,
               known: Dict[str, ProtocolMethod] = None) -> List[ProtocolRun]:
    """The runs of the grid, method-major (all seeds and ratios of a method together), after checking it.

    Raises:
        ProtocolError: an empty method / ratio / seed list, an unknown or repeated method, a ratio outside
            (0, 1], or a method without a config for a ratio; the message names it.
    """
    known = PROTOCOL_METHODS if known is None else known
    for label, values in (('methods', methods), ('ratios', ratios), ('seeds', seeds)):
        if not values:
            raise ProtocolError(f'the list of {label} is empty; give at least one')
        if len(set(values)) != len(values):
            raise ProtocolError(f'the list of {label} repeats a value: {list(values)}')
    for name in methods:
        if name not in known:
            raise ProtocolError(f'unknown method {name!r}; known methods: {", ".join(known)}')
    for ratio in ratios:
        if not 0 < ratio <= 1:
            raise ProtocolError(f'label ratio {ratio} is not in (0, 1]')
    for seed in seeds:
        if seed < 0:
            raise ProtocolError(f'seed {seed} is negative')
    runs = []
    for name in methods:
        for ratio in ratios:
            path = known[name].config_path(ratio, config_root)
            if not osp.isfile(path):
                raise ProtocolError(f'method {name!r} has no config for label ratio {label_ratio_name(ratio)}: '
                                    f'{path} does not exist')
            runs.extend(ProtocolRun(known[name], ratio, seed) for seed in seeds)
    return runs


def check_world(data_root: str, ratios: Sequence[float]) -> Dict[str, int]:
    """Check that ``data_root`` holds a converted three-way world and the labeled splits of ``ratios``.

    Returns:
        Image counts per info file name.

    Raises:
        ProtocolError: the folder, an info file (train / val / test) or a ratio's labeled / unlabeled split
            is missing; the message names the file and the command that writes it.
    """
    if not osp.isdir(data_root):
        raise ProtocolError(f'world not found: {data_root!r} is not a folder; generate it with tools/create_data.py '
                            'synthetic --test-scenes ... and convert it with tools/create_data.py nuscenes')
    counts = {}
    for split in ('train', 'val', 'test'):
        name = f'semibevseg_infos_{split}.json'
        path = osp.join(data_root, name)
        if not osp.isfile(path):
            hint = (' (the world has no test scenes: generate it with --test-scenes)'
                    if split == 'test' and osp.isfile(osp.join(data_root, 'semibevseg_infos_train.json')) else '')
            raise ProtocolError(f'world {data_root!r} has no {name}{hint}; convert it with tools/create_data.py '
                                f'nuscenes --root-path {data_root} --out-dir {data_root}')
        counts[name] = len(load_info_file(path)['data_list'])
    for ratio in ratios:
        for subset in ('labeled', 'unlabeled'):
            name = f'semibevseg_infos_train_{subset}-{label_ratio_name(ratio)}.json'
            if not osp.isfile(osp.join(data_root, name)):
                raise ProtocolError(
                    f'label ratio {label_ratio_name(ratio)} has no split file {osp.join(data_root, name)}; write it '
                    f'with tools/misc/split_labeled.py {osp.join(data_root, "semibevseg_infos_train.json")} '
                    f'--ratios {label_ratio_name(ratio)}')
            counts[name] = len(load_info_file(osp.join(data_root, name))['data_list'])
    return counts


def _dataset_of(cfg: Config, loader: str) -> dict:
    return cfg[loader]['dataset']


def run_config(run: ProtocolRun, config_root: str, work_dir: str, overrides: RunOverrides) -> Config:
    """The resolved config of one run: the method's config, the run's seed, the runner's overrides.

    Raises:
        ProtocolError: a validation subset that does not fit the world's validation split.
    """
    path = run.method.config_path(run.ratio, config_root)
    cfg = load_config(path)
    cfg.randomness = dict(cfg.get('randomness') or {}, seed=run.seed)
    # Evaluation is on its own split; never one object with the validation loader.
    cfg.test_dataloader = copy.deepcopy(cfg.test_dataloader)
    if overrides.data_root is not None:
        data_root = overrides.data_root.rstrip('/') + '/'
        for loader in LOADERS:
            if replace_data_roots(cfg[loader], data_root) == 0:
                raise ProtocolError(f'{path}: {loader} has no data_root to point at {data_root}')
    if overrides.num_workers is not None:
        for loader in LOADERS:
            cfg[loader].num_workers = overrides.num_workers
            cfg[loader].persistent_workers = overrides.num_workers > 0
    if overrides.max_iters is not None:
        val_interval = overrides.val_interval or max(1, overrides.max_iters // 8)
        if not 1 <= val_interval <= overrides.max_iters:
            raise ProtocolError(f'need 1 <= val_interval <= max_iters, got {val_interval} and {overrides.max_iters}')
        shorten_schedule(cfg, overrides.max_iters, val_interval)
        cfg.default_hooks.checkpoint.interval = val_interval
        logger = cfg.default_hooks.logger
        logger.interval = max(1, min(logger.get('interval', 50), val_interval // 2))
        cfg.log_processor.window_size = logger.interval
    for loader, samples in (('val_dataloader', overrides.val_samples), ('test_dataloader', overrides.test_samples)):
        if samples:
            _dataset_of(cfg, loader).pop('indices', None)
            evenly_spaced_subset(_dataset_of(cfg, loader), samples)
    _check_subset_fits(cfg, path)
    cfg.work_dir = work_dir
    return cfg


def _check_subset_fits(cfg: Config, path: str) -> None:
    for loader in ('val_dataloader', 'test_dataloader'):
        dataset = _dataset_of(cfg, loader)
        indices = dataset.get('indices')
        if not indices or isinstance(indices, int):
            continue
        info_path = osp.join(dataset.get('data_root', ''), dataset['ann_file'])
        if not osp.isfile(info_path):
            continue  # check_world names missing info files
        total = len(load_info_file(info_path)['data_list'])
        if max(indices) >= total:
            raise ProtocolError(f'{path}: {loader}.dataset.indices go up to {max(indices)} but {info_path} has '
                                f'{total} images (another world than the protocol\'s?); pass --val-samples N')


def config_fingerprint(cfg: Config) -> str:
    """SHA-256 of what the Runner builds from the config, without where it runs.

    Only the Runner's own arguments count (model, loaders, loops, optimiser, schedule, hooks, evaluators,
    randomness, ...), not the config's helper variables (``train_pipeline``, ``input_size``, ``protocol_*``):
    those reach the run only through the Runner's arguments, so renaming or regrouping them (a refactor of
    the config files) keeps the finished runs valid, while any change of what is built refuses them. The
    work dir, resume flag, checkpoint to load and launcher are where and how it runs, not what.
    """
    runner_arguments = runner_config_keys() - {'work_dir', 'experiment_name', 'resume', 'load_from', 'launcher'}
    content = {key: value for key, value in cfg.to_dict().items() if key in runner_arguments}
    return hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()


def final_checkpoint(cfg: Config) -> str:
    """``<work_dir>/iter_<max_iters>.pth``."""
    return osp.join(cfg.work_dir, f'iter_{cfg.train_cfg.max_iters}.pth')


def best_checkpoint(work_dir: str, validation: List[dict], key: str) -> Optional[str]:
    """The best-on-validation checkpoint: of mmengine's ``best_<key>_iter_<N>.pth`` files, the best by ``key``.

    Selecting by the validation curve, not by the newest file: a checkpoint holds the best score known
    before the validation of its own iteration, so after a resume mmengine's ``save_best`` may start a
    second ``best_*`` file instead of replacing the first; the better of the two is the best checkpoint.
    Ties go to the later iteration.
    """
    scores = {point['iter']: point.get(key) for point in validation}
    paths = [
        path for path in glob.glob(osp.join(work_dir, 'best_*_iter_*.pth'))
        if scores.get(_checkpoint_iter(path)) is not None
    ]
    return max(paths, key=lambda path: (scores[_checkpoint_iter(path)], _checkpoint_iter(path))) if paths else None


def _checkpoint_iter(path: str) -> int:
    match = re.search(r'iter_(\d+)\.pth$', path)
    return int(match.group(1)) if match else -1


def run_state(cfg: Config, fingerprint: str) -> str:
    """``'finished'``, ``'trained'``, ``'partial'``, ``'started'`` or ``'new'`` (see the module docstring).

    Raises:
        ProtocolError: the work dir holds a run of another config (the message names the work dir).
    """
    work_dir = cfg.work_dir
    for name in (RESULT_FILE, RUN_RECORD):
        path = osp.join(work_dir, name)
        if osp.isfile(path):
            with open(path) as stream:
                recorded = json.load(stream).get('fingerprint')
            if recorded != fingerprint:
                raise ProtocolError(
                    f'{work_dir} holds a run of another config ({name}: fingerprint {str(recorded)[:12]}, this '
                    f'run: {fingerprint[:12]}: other iterations, world, seed or config?); delete that folder or '
                    f'use another --work-dir, so results of two configs are never mixed')
    if osp.isfile(osp.join(work_dir, RESULT_FILE)):
        return 'finished'
    if osp.isfile(final_checkpoint(cfg)):
        return 'trained'
    if osp.isfile(osp.join(work_dir, 'last_checkpoint')):
        return 'partial'
    return 'started' if osp.isfile(osp.join(work_dir, RUN_RECORD)) else 'new'


def finished_runs_outside(
        grid: Sequence[ProtocolRun],
        protocol_dir: str,
        config_root: str,
        overrides: RunOverrides,
        known: Dict[str, ProtocolMethod] = None) -> Tuple[List[Tuple[ProtocolRun, Config]], List[str]]:
    """The finished runs of ``protocol_dir`` that ``grid`` does not name, so that the report of a call for a
    part of the grid still covers every run finished there, instead of rewriting it without them.

    A run counts only if its config, built with ``overrides`` (the same world, schedule and subsets as this
    call), has the fingerprint it was recorded with: a report never mixes runs of two configs.

    Returns:
        The runs with their configs, in folder order; and, per finished run left out, why (the folder named).
    """
    known = PROTOCOL_METHODS if known is None else known
    in_grid = {run.name for run in grid}
    included, left_out = [], []
    for record_path in sorted(glob.glob(osp.join(protocol_dir, '*', RUN_RECORD))):
        work_dir = osp.dirname(record_path)
        if osp.basename(work_dir) in in_grid or not osp.isfile(osp.join(work_dir, RESULT_FILE)):
            continue
        with open(record_path) as stream:
            record = json.load(stream)
        method = known.get(record.get('method'))
        if method is None:
            left_out.append(f'{work_dir}: method {record.get("method")!r} is not one of {", ".join(known)}')
            continue
        run = ProtocolRun(method, float(record['ratio']), int(record['seed']))
        if not osp.isfile(method.config_path(run.ratio, config_root)):
            left_out.append(f'{work_dir}: {method.config_path(run.ratio, config_root)} does not exist')
            continue
        try:
            cfg = run_config(run, config_root, work_dir, overrides)
            run_state(cfg, config_fingerprint(cfg))
        except ProtocolError as error:
            left_out.append(str(error))
            continue
        included.append((run, cfg))
    return included, left_out


def _build_runner(cfg: Config):
    from mmengine.registry import RUNNERS
    from mmengine.runner import Runner
    return Runner.from_cfg(cfg) if 'runner_type' not in cfg else RUNNERS.build(cfg)


def _release(runner) -> None:
    """Drop a finished runner (its loader workers above all) before the next one starts."""
    del runner
    gc.collect()


def evaluate_checkpoint(cfg: Config, checkpoint: str, work_dir: str,
                        experiment_name: str) -> Dict[str, Optional[float]]:
    """Metrics of ``checkpoint`` on the config's test split (NaN -> ``None``)."""
    test_cfg = copy.deepcopy(cfg)
    test_cfg.work_dir, test_cfg.load_from, test_cfg.resume = work_dir, checkpoint, False
    test_cfg.experiment_name = experiment_name
    runner = _build_runner(test_cfg)
    metrics = runner.test()
    _release(runner)
    return {key: _finite_or_none(value) for key, value in metrics.items()}


def _finite_or_none(value) -> Optional[float]:
    value = float(value)
    return None if math.isnan(value) or math.isinf(value) else value


def curves(work_dir: str, method: ProtocolMethod) -> Dict[str, list]:
    """Validation curve (every mIoU key, the selecting one first) and supervised-loss curve of a run."""
    train, val = load_scalars(work_dir)
    keys = [method.val_metric] + sorted({
        key
        for record in val
        for key in record if key.endswith('mIoU') and key != method.val_metric and '_' not in key
    })
    validation = [
        dict(iter=record['iter'], **{key: _finite_or_none(record[key])
                                     for key in keys if key in record}) for record in val if method.val_metric in record
    ]
    loss = [dict(iter=record['iter'], supervised_loss=_finite_or_none(supervised_loss(record))) for record in train]
    time_per_iter = sorted(record['time'] for record in train if 'time' in record)
    return dict(
        validation=validation,
        supervised_loss=loss,
        seconds_per_iter=time_per_iter[len(time_per_iter) // 2] if time_per_iter else None)


def execute_run(run: ProtocolRun, cfg: Config, log: Callable[[str], None] = print) -> dict:
    """Train (or resume) and test one run; return its result (also written to ``<work_dir>/test_metrics.json``).

    Raises:
        ProtocolError: the work dir holds another config's run.
        RuntimeError: training ended without the final checkpoint.
    """
    fingerprint = config_fingerprint(cfg)
    state = run_state(cfg, fingerprint)
    work_dir = cfg.work_dir
    result_path = osp.join(work_dir, RESULT_FILE)
    if state == 'finished':
        log(f'{run.name}: finished earlier, skipped ({result_path})')
        with open(result_path) as stream:
            result = json.load(stream)
        return dict(result, precision=recorded_precision(work_dir, result))
    precision, precision_reason = training_precision(cfg)
    config_path = run.method.config_path(run.ratio, '')
    record_path = osp.join(work_dir, RUN_RECORD)
    record = None
    if osp.isfile(record_path):
        with open(record_path) as stream:
            record = json.load(stream)
    if state in ('partial', 'trained'):
        started_in = recorded_precision(work_dir, record)
        if started_in is not None and started_in != precision:
            raise ProtocolError(
                f'{run.name} trained in {started_in} ({work_dir}), but this machine would continue it in '
                f'{precision_reason}; a run is never continued in another precision: resume it on a machine '
                f'that trains in {started_in}, or delete {work_dir} to train it here from iteration 0')
    if state in ('new', 'started') or record is None:
        # A run that restarts from iteration 0 is recorded afresh, in the precision it now trains in.
        record = dict(
            run=run.name,
            method=run.method.name,
            ratio=run.ratio,
            seed=run.seed,
            config=config_path.lstrip('/'),
            fingerprint=fingerprint,
            precision=precision)
        write_json_atomic(record_path, record, indent=2)
        cfg.dump(osp.join(work_dir, 'protocol_config.py'))
    started = time.perf_counter()
    if state == 'trained':
        log(f'{run.name}: already trained ({final_checkpoint(cfg)}); testing')
    else:
        train_cfg = copy.deepcopy(cfg)
        train_cfg.resume, train_cfg.load_from = state == 'partial', None
        train_cfg.experiment_name = f'{run.name}-train'
        log(
            f'{run.name}: ' + {
                'partial': 'resuming from its last checkpoint',
                'started': 'stopped before its first checkpoint: training from iteration 0',
                'new': 'training'
            }[state] + f' ({cfg.train_cfg.max_iters} iterations, work dir {work_dir})')
        runner = _build_runner(train_cfg)
        runner.train()
        _release(runner)
    train_seconds = time.perf_counter() - started
    final = final_checkpoint(cfg)
    if not osp.isfile(final):
        raise RuntimeError(f'{run.name}: training ended without its final checkpoint {final}')
    run_curves = curves(work_dir, run.method)
    best = best_checkpoint(work_dir, run_curves['validation'], run.method.val_metric)
    test_started = time.perf_counter()
    final_metrics = evaluate_checkpoint(cfg, final, osp.join(work_dir, 'test_final'), f'{run.name}-test-final')
    if best is None:
        best_metrics = None
    elif _checkpoint_iter(best) == cfg.train_cfg.max_iters:
        best_metrics = final_metrics  # the same weights: the best validation was the last one
    else:
        best_metrics = evaluate_checkpoint(cfg, best, osp.join(work_dir, 'test_best'), f'{run.name}-test-best')
    best_val = None
    if best:
        best_iter = _checkpoint_iter(best)
        best_val = next((point.get(run.method.val_metric)
                         for point in run_curves['validation'] if point['iter'] == best_iter), None)
    result = dict(
        run=run.name,
        method=run.method.name,
        ratio=run.ratio,
        seed=run.seed,
        evaluated=run.method.evaluated,
        config=config_path.lstrip('/'),
        fingerprint=fingerprint,
        precision=recorded_precision(work_dir, record) or precision,
        max_iters=cfg.train_cfg.max_iters,
        final=dict(checkpoint=final, iter=cfg.train_cfg.max_iters, test=final_metrics),
        best_val=dict(
            checkpoint=best,
            iter=_checkpoint_iter(best) if best else None,
            selected_on=run.method.val_metric,
            val_score=best_val,
            test=best_metrics),
        curves=run_curves,
        resumed=state in ('partial', 'trained'),
        seconds=dict(train_this_session=train_seconds, test=time.perf_counter() - test_started))
    write_json_atomic(result_path, result, indent=2)
    log(f'{run.name}: test mIoU {_percent(final_metrics.get("mIoU"))} (final checkpoint), '
        f'{_percent((best_metrics or {}).get("mIoU"))} (best on validation) -> {result_path}')
    return result


def _percent(value: Optional[float]) -> str:
    return '-' if value is None else f'{100 * value:.2f}'
