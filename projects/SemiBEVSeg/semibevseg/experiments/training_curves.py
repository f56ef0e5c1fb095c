"""Training curves from mmengine's ``scalars.json`` logs: losses and validation mIoU against iteration.

mmengine's ``LocalVisBackend`` writes one JSON object per line to
``<work_dir>/<timestamp>/vis_data/scalars.json``: training lines carry ``iter`` (and ``loss``, ``lr``, each
loss term), validation lines the metrics (``mIoU``, ``IoU_<class>``; ``teacher/mIoU`` and ``student/mIoU``
under ``mmdet.TeacherStudentValLoop``). A resumed run has several timestamp folders; they are read in order.
Used by ``tools/analysis_tools/analyze_logs.py`` (also for its ``--keys`` plots and ``--summary`` timings),
the quickstart report and the protocol runner.
"""
import glob
import json
import math
import os.path as osp
from typing import Dict, List, Optional, Sequence, Tuple

import matplotlib

matplotlib.use('Agg')  # files only; no display on servers or CI
from matplotlib.figure import Figure  # noqa: E402

from ..fileio import write_figure_atomic  # noqa: E402

Records = List[dict]


def scalar_files(work_dir: str) -> List[str]:
    """``scalars.json`` files of a work dir (or the file itself), oldest run first."""
    if osp.isfile(work_dir):
        return [work_dir]
    files = sorted(glob.glob(osp.join(work_dir, '*', 'vis_data', 'scalars.json')))
    if not files:
        raise FileNotFoundError(f'no <timestamp>/vis_data/scalars.json under {work_dir!r}: was it trained with '
                                'the LocalVisBackend?')
    return files


def load_scalars(work_dir: str) -> Tuple[Records, Records]:
    """Training and validation records of a run, each sorted by iteration.

    Validation records get an ``iter``: their ``step`` when it is an iteration count, else (mmengine logs
    validation at ``step = epoch`` unless ``log_metric_by_epoch=False``) the last training iteration
    logged before them.

    Raises:
        FileNotFoundError: no ``scalars.json`` under ``work_dir``.
        ValueError: a line that is not JSON (the message names the file and line).
    """
    train, val = [], []
    for path in scalar_files(work_dir):
        last_iter = 0
        with open(path) as handle:
            for number, line in enumerate(handle, 1):
                if not line.strip():
                    continue
                try:
                    record = json.loads(line)
                except json.JSONDecodeError as error:
                    raise ValueError(f'{path}:{number}: not a JSON line ({error})') from None
                if 'iter' in record:
                    last_iter = record['iter']
                    train.append(record)
                else:
                    step = record.get('step', 0)
                    val.append(dict(record, iter=step if step >= last_iter and step > 0 else last_iter))
    # A resumed run repeats iterations: keep the newest record of each.
    return ([r
             for _, r in sorted({r['iter']: r
                                 for r in train}.items())], [r for _, r in sorted({r['iter']: r
                                                                                   for r in val}.items())])


def _supervised_network(key: str) -> str:
    """The network a supervised loss term belongs to (``sup_loss_dice`` -> ``sup``, ``sup_1_loss_bce`` ->
    ``sup_1``), or ``''`` for any other key; semi-supervised runs log their labeled terms as ``sup_*``."""
    return key[:key.index('_loss')] if key.startswith('sup_') and '_loss' in key else ''


def supervised_loss(record: dict) -> float:
    """The supervised loss of a training record, comparable across methods: ``loss`` of a supervised run;
    the sum of the ``sup_loss*`` terms of a semi-supervised one; with several networks (CPS:
    ``sup_1_loss*``, ``sup_2_loss*``), the mean over networks of their sums."""
    per_network = {}
    for key, value in record.items():
        network = _supervised_network(key)
        if network:
            per_network[network] = per_network.get(network, 0.0) + float(value)
    if per_network:
        return sum(per_network.values()) / len(per_network)
    return float(record.get('loss', math.nan))


def unlabeled_loss_keys(records: Records) -> List[str]:
    """Loss keys of the unlabeled terms: every ``loss_*`` of a semi-supervised record (one with ``sup_*``
    terms): consistency, cross pseudo-supervision, strong views, feature perturbation."""
    return sorted({
        key
        for record in records if any(_supervised_network(k) for k in record) for key in record
        if key.startswith('loss_')
    })


def miou_keys(records: Records) -> List[str]:
    """Overall mIoU keys (``mIoU``, ``teacher/mIoU``, ``student/mIoU``), no depth-range breakdowns."""
    return sorted({
        key
        for record in records
        for key in record if key == 'mIoU' or (key.endswith('/mIoU') and key.count('_') == 0)
    })


def plot_curves(runs: Dict[str, Tuple[Records, Records]], out: str, title: str = None) -> List[str]:
    """One PNG with the supervised loss, the unlabeled losses and the validation mIoU of every run.

    Args:
        runs: name -> ``(train records, val records)`` from :func:`load_scalars`.
        out: PNG path (written atomically).
        title: Optional figure title.

    Returns:
        The plotted series names (``run: key``).
    """
    has_unlabeled = any(unlabeled_loss_keys(train) for train, _ in runs.values())
    columns = 3 if has_unlabeled else 2
    figure = Figure(figsize=(5.2 * columns, 4.0), dpi=100)
    axes = [figure.add_subplot(1, columns, i + 1) for i in range(columns)]
    plotted = []
    for name, (train, val) in runs.items():
        if train:
            axes[0].plot([r['iter'] for r in train], [supervised_loss(r) for r in train], label=name)
            plotted.append(f'{name}: supervised loss')
        if has_unlabeled:
            for key in unlabeled_loss_keys(train):
                points = [(r['iter'], r[key]) for r in train if key in r and r[key] > 0]
                if points:
                    axes[1].plot(*zip(*points), label=f'{name} {key}')
                    plotted.append(f'{name}: {key}')
        for key in miou_keys(val):
            points = [(r['iter'], 100 * r[key]) for r in val if key in r and not math.isnan(r[key])]
            if points:
                branch = key.split('/')[0] if '/' in key else None
                axes[-1].plot(
                    *zip(*points),
                    marker='o',
                    linestyle='-' if branch != 'student' else '--',
                    label=f'{name} ({branch})' if branch else name)
                plotted.append(f'{name}: {key}')
    axes[0].set_title('supervised loss (labeled batch)')
    axes[-1].set_title('validation mIoU (%)')
    if has_unlabeled:
        axes[1].set_title('unlabeled losses (weighted)')
        if any(axes[1].get_lines()):
            axes[1].set_yscale('log')
    _finish_and_write(figure, axes, title, out)
    return plotted


def logged_keys(runs: Dict[str, Tuple[Records, Records]]) -> List[str]:
    """Every numeric key any run logged (training and validation), ``iter`` / ``step`` excluded."""
    keys = set()
    for train, val in runs.values():
        for record in train + val:
            keys.update(key for key, value in record.items() if isinstance(value, (int, float)))
    return sorted(keys - {'iter', 'step'})


def plot_keys(runs: Dict[str, Tuple[Records, Records]], keys: Sequence[str], out: str, title: str = None) -> List[str]:
    """One subplot per key, one line per run, against iteration; the PNG is written atomically.

    Returns:
        The plotted series names (``run: key``).

    Raises:
        ValueError: a key no run logged (the message lists the keys that exist).
    """
    available = logged_keys(runs)
    missing = [key for key in keys if key not in available]
    if missing:
        raise ValueError(f'no run logged {missing}; logged keys: {available}')
    columns = min(3, len(keys))
    rows = math.ceil(len(keys) / columns)
    figure = Figure(figsize=(5.2 * columns, 3.8 * rows), dpi=100)
    plotted = []
    for index, key in enumerate(keys):
        axes = figure.add_subplot(rows, columns, index + 1)
        for name, (train, val) in runs.items():
            is_val = any(key in r for r in val)
            points = [(r['iter'], r[key]) for r in (val if is_val else train)
                      if isinstance(r.get(key), (int, float)) and not math.isnan(r[key])]
            if points:
                axes.plot(*zip(*points), marker='o' if is_val else None, label=name)
                plotted.append(f'{name}: {key}')
        axes.set_title(key)
    _finish_and_write(figure, figure.axes, title, out)
    return plotted


def _finish_and_write(figure: Figure, axes: Sequence, title: Optional[str], out: str) -> None:
    """Iteration x-labels, grids and legends on ``axes``, the optional title, then the PNG written atomically."""
    for ax in axes:
        ax.set_xlabel('iteration')
        ax.grid(alpha=0.3)
        if ax.get_lines():
            ax.legend(fontsize=8)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    write_figure_atomic(out, figure)


def train_time_summary(train: Records) -> Dict[str, float]:
    """Seconds per iteration from the ``time`` / ``data_time`` mmengine logs (each a window average).

    Returns:
        ``last_iter``, ``mean_s_per_iter`` (over the logged windows, the first one left out when there are
        several: it carries start-up), ``std_s_per_iter``, ``slowest_s_per_iter`` / ``fastest_s_per_iter``
        with their ``*_iter``, ``mean_data_s_per_iter`` and ``estimated_hours`` (mean x last iteration).

    Raises:
        ValueError: no training record carries ``time``.
    """
    timed = [r for r in train if isinstance(r.get('time'), (int, float))]
    if not timed:
        raise ValueError('no training record has a "time" entry (is the IterTimerHook in default_hooks?)')
    steady = timed[1:] if len(timed) > 1 else timed
    times = [r['time'] for r in steady]
    mean = sum(times) / len(times)
    slowest, fastest = max(steady, key=lambda r: r['time']), min(steady, key=lambda r: r['time'])
    data = [r['data_time'] for r in steady if isinstance(r.get('data_time'), (int, float))]
    last_iter = int(timed[-1]['iter'])
    return dict(
        last_iter=last_iter,
        mean_s_per_iter=mean,
        std_s_per_iter=math.sqrt(sum((t - mean)**2 for t in times) / len(times)),
        slowest_s_per_iter=slowest['time'],
        slowest_iter=int(slowest['iter']),
        fastest_s_per_iter=fastest['time'],
        fastest_iter=int(fastest['iter']),
        mean_data_s_per_iter=sum(data) / len(data) if data else float('nan'),
        estimated_hours=mean * last_iter / 3600.0)


def format_summary(name: str, summary: Dict[str, float]) -> str:
    """One line on the training time of run ``name`` from its :func:`train_time_summary`."""
    return (f'{name}: {summary["last_iter"]} iterations, {summary["mean_s_per_iter"]:.3f} s/iter '
            f'(std {summary["std_s_per_iter"]:.3f}; data {summary["mean_data_s_per_iter"]:.3f}), slowest '
            f'{summary["slowest_s_per_iter"]:.3f} at iter {summary["slowest_iter"]}, fastest '
            f'{summary["fastest_s_per_iter"]:.3f} at iter {summary["fastest_iter"]}; about '
            f'{summary["estimated_hours"]:.2f} h of training')
