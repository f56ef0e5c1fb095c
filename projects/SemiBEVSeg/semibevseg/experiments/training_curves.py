"""Training curves from mmengine's ``scalars.json`` logs: losses and validation mIoU against iteration.

mmengine's ``LocalVisBackend`` writes one JSON object per line to
``<work_dir>/<timestamp>/vis_data/scalars.json``: training lines carry ``iter`` (and ``loss``, ``lr``, each
loss term), validation lines the metrics (``mIoU``, ``IoU_<class>``; ``teacher/mIoU`` and ``student/mIoU``
under ``mmdet.TeacherStudentValLoop``). A resumed run has several timestamp folders; they are read in order.
Used by ``tools/analysis_tools/analyze_logs.py``, the quickstart report and the protocol runner.
"""
import glob
import json
import math
import os
import os.path as osp
import tempfile
from typing import Dict, List, Tuple

import matplotlib

matplotlib.use('Agg')  # files only; no display on servers or CI
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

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
    return ([r for _, r in sorted({r['iter']: r for r in train}.items())],
            [r for _, r in sorted({r['iter']: r for r in val}.items())])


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
    return sorted({key for record in records if any(_supervised_network(k) for k in record)
                   for key in record if key.startswith('loss_')})


def miou_keys(records: Records) -> List[str]:
    """Overall mIoU keys (``mIoU``, ``teacher/mIoU``, ``student/mIoU``), no depth-range breakdowns."""
    return sorted({key for record in records for key in record
                   if key == 'mIoU' or (key.endswith('/mIoU') and key.count('_') == 0)})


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
                axes[-1].plot(*zip(*points), marker='o', linestyle='-' if branch != 'student' else '--',
                              label=f'{name} ({branch})' if branch else name)
                plotted.append(f'{name}: {key}')
    axes[0].set_title('supervised loss (labeled batch)')
    axes[-1].set_title('validation mIoU (%)')
    if has_unlabeled:
        axes[1].set_title('unlabeled losses (weighted)')
        if any(axes[1].get_lines()):
            axes[1].set_yscale('log')
    for ax in axes:
        ax.set_xlabel('iteration')
        ax.grid(alpha=0.3)
        if ax.get_lines():
            ax.legend(fontsize=8)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    write_figure_atomic(figure, out)
    return plotted


def write_figure_atomic(figure: Figure, path: str) -> None:
    """Save ``figure`` as a PNG at ``path`` through a temporary file and a rename (never half a file)."""
    directory = osp.dirname(osp.abspath(path))
    os.makedirs(directory, exist_ok=True)
    handle, tmp_path = tempfile.mkstemp(prefix=osp.basename(path) + '.', suffix='.tmp.png', dir=directory)
    os.close(handle)
    try:
        FigureCanvasAgg(figure).print_png(tmp_path)
        os.replace(tmp_path, path)
    finally:
        if osp.exists(tmp_path):
            os.remove(tmp_path)
