"""The protocol's outputs: one results JSON, a Markdown table and curves, from the per-run results.

Numbers are test-scene IoUs of the final checkpoint (the protocol's result), with the best-on-validation
checkpoint's beside them; mean and sample standard deviation over seeds per method and label ratio, and the
paired per-seed differences to the baseline, and of each method to its control (the method it differs from by
one step): same ratio (so the same labeled images), same seed, and the same training precision (a
bfloat16 run is never paired with a float32 one), each with its paired t interval; and how every run trained
(its validation curve and last interval), to tell whether it had flattened.
"""
import math
import os.path as osp
import statistics
from typing import Dict, List, Optional, Sequence

import matplotlib

matplotlib.use('Agg')  # files only; no display on servers or CI
from matplotlib.figure import Figure  # noqa: E402
from scipy import stats as scipy_stats  # noqa: E402

from ..datasets.converters import label_ratio_name  # noqa: E402
from ..fileio import write_figure_atomic, write_json_atomic, write_text_atomic  # noqa: E402
from .paper_reference import COMPONENTS, PAPER_COMPONENT_ABLATION  # noqa: E402
from .protocol import ProtocolMethod  # noqa: E402


def _mean_std(values: Sequence[Optional[float]]) -> Dict[str, Optional[float]]:
    """Mean and sample standard deviation (n - 1; 0 for one value) of the defined values, with their count."""
    present = [value for value in values if value is not None and not math.isnan(value)]
    if not present:
        return dict(mean=None, std=None, n=0)
    return dict(
        mean=statistics.fmean(present), std=statistics.stdev(present) if len(present) > 1 else 0.0, n=len(present))


def _metric(result: dict, checkpoint: str, key: str) -> Optional[float]:
    test = (result.get(checkpoint) or {}).get('test') or {}
    return test.get(key)


def _by_method_ratio(cells: List[Dict]) -> Dict[tuple, Dict]:
    return {(cell['method'], cell['ratio']): cell for cell in cells}


def summarize(results: List[dict], class_names: Sequence[str], baseline: str,
              methods: Sequence[ProtocolMethod] = ()) -> Dict:
    """Per (method, ratio): mean / std of the test mIoU and per-class IoU over seeds, paired differences.

    Args:
        results: Per-run results (``execute_run``).
        class_names: The BEV classes, for the ``IoU_<class>`` keys.
        baseline: Method the paired differences are taken to.
        methods: The grid's methods, for their controls (``ProtocolMethod.control``).

    Returns:
        ``{'cells': [...], 'methods': [...], 'ratios': [...]}``; every cell holds ``method``, ``ratio``,
        ``seeds``, ``mIoU`` and ``best_val_mIoU`` (mean / std / n), ``per_seed`` mIoU, ``IoU`` per class
        (mean / std / n); for methods other than the baseline, ``paired_difference`` (per seed and
        mean / std over the seeds both have); and for a method of ``methods`` whose control has runs at that
        ratio, ``control_difference`` (the same, to the control), so that results.json holds every number
        the report prints.
    """
    controls = {method.name: method.control for method in methods if method.control}
    method_names = list(dict.fromkeys(result['method'] for result in results))
    ratios = sorted({result['ratio'] for result in results})
    by_cell: Dict[tuple, Dict[int, dict]] = {}
    for result in results:
        by_cell.setdefault((result['method'], result['ratio']), {})[result['seed']] = result
    cells = []
    for method in method_names:
        for ratio in ratios:
            runs = by_cell.get((method, ratio))
            if not runs:
                continue
            seeds = sorted(runs)
            per_seed = {str(seed): _metric(runs[seed], 'final', 'mIoU') for seed in seeds}
            cell = dict(
                method=method,
                ratio=ratio,
                seeds=seeds,
                evaluated=runs[seeds[0]].get('evaluated'),
                precision={str(seed): runs[seed].get('precision')
                           for seed in seeds},
                mIoU=_mean_std(list(per_seed.values())),
                per_seed=per_seed,
                best_val_mIoU=_mean_std([_metric(runs[seed], 'best_val', 'mIoU') for seed in seeds]),
                IoU={
                    name: _mean_std([_metric(runs[seed], 'final', f'IoU_{name}') for seed in seeds])
                    for name in class_names
                })
            cells.append(cell)
    by_method_ratio = _by_method_ratio(cells)
    for cell in cells:
        base = by_method_ratio.get((baseline, cell['ratio']))
        if cell['method'] != baseline and base:
            cell['paired_difference'] = paired_difference(cell, base)
        control = by_method_ratio.get((controls.get(cell['method']), cell['ratio']))
        if control:
            cell['control_difference'] = paired_difference(cell, control)
    return dict(cells=cells, methods=method_names, ratios=ratios, baseline=baseline)


def paired_difference(cell: Dict, other: Dict) -> Dict:
    """Per-seed test mIoU differences of one ``summarize`` cell to another of the same ratio.

    Only seeds both have, with a result in both and trained in the same precision, are paired; seeds of
    another precision are listed instead.

    Returns:
        ``baseline`` (the other cell's method), ``per_seed`` differences, ``not_paired_other_precision`` (seeds),
        mean / std / n over the paired seeds and ``ci95``, the paired t interval of the mean ([low, high];
        None below two pairs): with three seeds its half-width is 2.48 standard deviations of the differences,
        which is what a mean difference has to be read against.
    """
    differences, other_precision = {}, []
    for seed in map(str, cell['seeds']):
        ours, theirs = cell['per_seed'][seed], other['per_seed'].get(seed)
        if ours is None or theirs is None:
            continue
        if cell['precision'][seed] != other['precision'][seed]:
            other_precision.append(int(seed))
            continue
        differences[seed] = ours - theirs
    summary = _mean_std(list(differences.values()))
    ci95 = None
    if summary['n'] > 1:
        half_width = scipy_stats.t.ppf(0.975, summary['n'] - 1) * summary['std'] / math.sqrt(summary['n'])
        ci95 = [summary['mean'] - half_width, summary['mean'] + half_width]
    return dict(
        baseline=other['method'],
        per_seed=differences,
        not_paired_other_precision=other_precision,
        ci95=ci95,
        **summary)


def _interval_text(difference: Dict) -> str:
    interval = difference.get('ci95')
    return '-' if interval is None else f'{100 * interval[0]:+.2f} to {100 * interval[1]:+.2f}'


def _pct(stats: Dict[str, Optional[float]], signed: bool = False) -> str:
    if stats.get('mean') is None:
        return '-'
    mean = f'{100 * stats["mean"]:+.2f}' if signed else f'{100 * stats["mean"]:.2f}'
    return mean if stats.get('n', 0) < 2 else f'{mean} ± {100 * stats["std"]:.2f}'


def _pct_with_n(stats: Optional[Dict[str, Optional[float]]], signed: bool = False) -> str:
    if not stats or not stats.get('n'):
        return '-'
    return f'{_pct(stats, signed)} (n={stats["n"]})'


def _per_seed_text(difference: Dict) -> str:
    per_seed = [f'{seed}: {100 * value:+.2f}' for seed, value in difference['per_seed'].items()]
    return ', '.join(per_seed + [f'{seed}: other precision' for seed in difference['not_paired_other_precision']])


def control_table(summary: Dict, methods: Sequence[ProtocolMethod], ratios: Sequence[float]) -> List[str]:
    """Markdown lines: every method with a control beside its paired difference to it, what its step adds.

    Args:
        summary: ``summarize``'s output for these ``methods`` (its cells' ``control_difference``).
        methods: The grid's methods, in the table's order; those without a control are left out.
        ratios: Label ratios, three columns each (mean ± std (n), 95 % interval, per seed); '-' until both have
            a result.

    Returns:
        The section's lines; none when no method has a control.
    """
    with_control = [method for method in methods if method.control]
    if not with_control:
        return []
    cells = _by_method_ratio(summary['cells'])
    header = '| method | control | step | ' + ' | '.join(f'{100 * r:g} %: mean ± std | 95 % CI | per seed'
                                                         for r in ratios)
    lines = [
        "## What each step adds: paired per-seed difference to the method's control (test mIoU, points)", '',
        'Each method differs from its control by one step. Every run of a ratio trains on the same labeled images '
        'and a pair shares the seed; a Mean Teacher draws its labeled batches through another sampler than a '
        'supervised run, so a pair of the two kinds does not share the data order, and only more seeds shrink '
        'that part. The 95 % CI is the paired t interval of the mean over the seeds (n - 1 degrees of freedom).', '',
        header + ' |', '| :--- | :--- | :--- |' + ' ---: | ---: | :--- |' * len(ratios)
    ]
    for method in with_control:
        row = [method.name, method.control, method.step]
        for ratio in ratios:
            difference = (cells.get((method.name, ratio)) or {}).get('control_difference')
            row += ([_pct_with_n(difference, signed=True),
                     _interval_text(difference),
                     _per_seed_text(difference)] if difference else ['-'] * 3)
        lines.append('| ' + ' | '.join(row) + ' |')
    return lines


def paper_ablation_table(summary: Dict, methods: Sequence[ProtocolMethod], ratios: Sequence[float]) -> List[str]:
    """Markdown lines: every method beside the row of the paper's component ablation with its components.

    Per label ratio: the paper's mIoU with its difference to the paper's sup-only row (marked "(paper)"),
    this protocol's test mIoU (mean ± std over seeds, n) and its paired difference to the baseline. Methods
    without a result yet keep their row ('-'); a method beyond the paper gets no paper number.

    Args:
        summary: ``summarize``'s output.
        methods: The grid's methods, in the table's order.
        ratios: Label ratios, one group of columns each.
    """
    cells = _by_method_ratio(summary['cells'])
    baseline = summary['baseline']
    paper_baseline = PAPER_COMPONENT_ABLATION[('L_sup', )]
    lines = [
        "## Beside the paper's component ablation (mIoU, %)", '',
        "The paper: nuScenes, PON ResNet-50, its validation split; here: this protocol's world and configs, test "
        f'scenes, final checkpoint. Levels differ by construction: compare the differences to {baseline}.', '',
        '| ' + ' | '.join(COMPONENTS) + ' | method | ' +
        ' | '.join(f'{100 * r:g} % (paper) | {100 * r:g} % here | here - {baseline}, paired' for r in ratios) + ' |',
        '|' + ' :---: |' * len(COMPONENTS) + ' :--- |' + ' ---: | ---: | ---: |' * len(ratios)
    ]
    for method in methods:
        row = ['x' if component in method.components else '' for component in COMPONENTS] + [method.name]
        paper = PAPER_COMPONENT_ABLATION.get(tuple(c for c in COMPONENTS if c in method.components))
        paper = paper if method.in_paper else None
        for ratio in ratios:
            cell = cells.get((method.name, ratio)) or {}
            if paper and ratio in paper:
                difference = paper[ratio] - paper_baseline[ratio]
                row.append(f'{paper[ratio]:.1f}' + (f', {difference:+.1f}' if method.name != baseline else '') +
                           ' (paper)')
            else:
                row.append('beyond the paper' if not method.in_paper else '-')
            row += [_pct_with_n(cell.get('mIoU')), _pct_with_n(cell.get('paired_difference'), signed=True)]
        lines.append('| ' + ' | '.join(row) + ' |')
    return lines


def markdown_report(summary: Dict,
                    class_names: Sequence[str],
                    title: str,
                    notes: Sequence[str] = (),
                    tables: Sequence[Sequence[str]] = ()) -> str:
    """The Markdown tables: mIoU per method and ratio, paired differences, per-class IoU per ratio.

    ``tables`` (Markdown lines each, e.g. ``control_table``'s and ``paper_ablation_table``'s) follow the paired
    differences in their order; empty ones are left out.
    """
    lines = [f'# {title}', '']
    lines.extend(notes)
    if notes:
        lines.append('')
    ratios = summary['ratios']
    cells = _by_method_ratio(summary['cells'])
    header = '| method | evaluated | precision | ' + ' | '.join(f'{100 * r:g} % labels' for r in ratios) + ' |'
    lines += [
        '## Test mIoU (%), final checkpoint, mean ± std over seeds', '', header,
        '| :--- | :--- | :--- |' + ' ---: |' * len(ratios)
    ]
    for method in summary['methods']:
        row = [
            _pct(cells[(method, r)]['mIoU']) + f' (n={cells[(method, r)]["mIoU"]["n"]})' if
            (method, r) in cells else '-' for r in ratios
        ]
        evaluated = next((cells[(method, r)]['evaluated'] for r in ratios if (method, r) in cells), '-')
        precisions = sorted({
            str(precision)
            for r in ratios if (method, r) in cells for precision in cells[(method, r)]['precision'].values()
        })
        lines.append(f'| {method} | {evaluated} | {", ".join(precisions)} | ' + ' | '.join(row) + ' |')
    lines += [
        '', f'## Paired per-seed difference to {summary["baseline"]} (test mIoU, points)', '',
        '| method | ' + ' | '.join(f'{100 * r:g} %: mean ± std | 95 % CI | per seed' for r in ratios) + ' |',
        '| :--- |' + ' ---: | ---: | :--- |' * len(ratios)
    ]
    for method in summary['methods']:
        if method == summary['baseline']:
            continue
        row = []
        for ratio in ratios:
            difference = (cells.get((method, ratio)) or {}).get('paired_difference')
            if not difference:
                row += ['-'] * 3
                continue
            row += [_pct(difference, signed=True), _interval_text(difference), _per_seed_text(difference)]
        lines.append(f'| {method} | ' + ' | '.join(row) + ' |')
    for table in tables:
        if table:
            lines += [''] + list(table)
    lines += [
        '', '## Best-on-validation checkpoint, test mIoU (%)', '',
        '| method | ' + ' | '.join(f'{100 * r:g} %' for r in ratios) + ' |', '| :--- |' + ' ---: |' * len(ratios)
    ]
    for method in summary['methods']:
        lines.append(f'| {method} | ' + ' | '.join(
            _pct(cells[(method, r)]['best_val_mIoU']) if (method, r) in cells else '-' for r in ratios) + ' |')
    for ratio in ratios:
        methods = [m for m in summary['methods'] if (m, ratio) in cells]
        lines += [
            '', f'## Per-class test IoU (%) at {100 * ratio:g} % labels, mean ± std over seeds', '',
            '| class | ' + ' | '.join(methods) + ' |', '| :--- |' + ' ---: |' * len(methods)
        ]
        for name in class_names:
            lines.append(f'| {name} | ' + ' | '.join(_pct(cells[(m, ratio)]['IoU'][name]) for m in methods) + ' |')
        lines.append('| **mIoU** | ' + ' | '.join(_pct(cells[(m, ratio)]['mIoU']) for m in methods) + ' |')
    return '\n'.join(lines) + '\n'


def training_table(results: List[dict]) -> List[str]:
    """Markdown lines: how every run trained, so that whether its curve had flattened can be read off.

    Per run: the validation mIoU of the evaluated network at every validation, its gain over the last
    validation interval, the mean supervised loss over that interval, the median seconds per iteration and
    the checkpoint selected on validation.

    Args:
        results: Per-run results (``execute_run``), in the table's order.

    Returns:
        The section's lines; none without results.
    """
    if not results:
        return []
    lines = [
        '## Training: validation curves and the last interval', '',
        'Validation mIoU (%) of the evaluated network at every validation; the last interval runs from the '
        'second-to-last validation to the last.', '',
        '| run | evaluated | validation mIoU along the run | last interval: gain | last interval: supervised loss '
        '| s / iteration | best on validation (iteration) |', '| :--- | :--- | :--- | ---: | ---: | ---: | ---: |'
    ]
    for result in results:
        key = result['best_val']['selected_on']
        validation = [(point['iter'], point[key]) for point in result['curves']['validation']
                      if point.get(key) is not None]
        gain, loss = '-', '-'
        if len(validation) > 1:
            (start, before), (end, last) = validation[-2:]
            gain = f'{100 * (last - before):+.2f}'
            interval = [
                point['supervised_loss'] for point in result['curves']['supervised_loss']
                if start < point['iter'] <= end and point['supervised_loss'] is not None
            ]
            loss = f'{statistics.fmean(interval):.3f}' if interval else '-'
        seconds = result['curves'].get('seconds_per_iter')
        lines.append(f'| {result["run"]} | {result.get("evaluated") or "-"} | '
                     f'{", ".join(f"{100 * value:.2f}" for _, value in validation) or "-"} | {gain} | {loss} | '
                     f'{f"{seconds:.2f}" if seconds else "-"} | {result["best_val"].get("iter", "-")} |')
    return lines


def plot_protocol_curves(results: List[dict], out_dir: str) -> List[str]:
    """One PNG per label ratio: supervised loss and validation mIoU against iteration, per method and seed.

    Returns:
        The PNG paths (written atomically).
    """
    paths = []
    for ratio in sorted({result['ratio'] for result in results}):
        figure = Figure(figsize=(11, 4.2), dpi=100)
        loss_axis, val_axis = figure.add_subplot(1, 2, 1), figure.add_subplot(1, 2, 2)
        methods = list(dict.fromkeys(result['method'] for result in results))
        colours = {method: f'C{index % 10}' for index, method in enumerate(methods)}
        for result in (r for r in results if r['ratio'] == ratio):
            colour, label = colours[result['method']], f'{result["method"]} seed {result["seed"]}'
            loss = [(p['iter'], p['supervised_loss']) for p in result['curves']['supervised_loss']
                    if p['supervised_loss'] is not None]
            if loss:
                loss_axis.plot(*zip(*loss), color=colour, alpha=0.6, linewidth=1, label=label)
            key = result['best_val']['selected_on']
            val = [(p['iter'], 100 * p[key]) for p in result['curves']['validation'] if p.get(key) is not None]
            if val:
                val_axis.plot(*zip(*val), color=colour, marker='o', markersize=3, alpha=0.8, label=label)
        loss_axis.set_title('supervised loss (labeled batch)')
        val_axis.set_title('validation mIoU (%) of the evaluated network')
        for axis in (loss_axis, val_axis):
            axis.set_xlabel('iteration')
            axis.grid(alpha=0.3)
            if axis.get_lines():
                axis.legend(fontsize=6, ncol=2)
        figure.suptitle(f'protocol curves at {100 * ratio:g} % labels')
        figure.tight_layout()
        path = osp.join(out_dir, f'curves_{label_ratio_name(ratio)}.png')
        write_figure_atomic(path, figure)
        paths.append(path)
    return paths


def write_protocol_outputs(results: List[dict],
                           out_dir: str,
                           class_names: Sequence[str],
                           baseline: str,
                           protocol: Dict,
                           title: str,
                           methods: Sequence[ProtocolMethod] = ()) -> Dict[str, object]:
    """Write ``results.json`` (every run + the summary), ``results.md`` (with every run's training) and the
    curves into ``out_dir``.

    Args:
        results: Per-run results of the finished runs.
        out_dir: Output folder.
        class_names: BEV classes.
        baseline: Method of the paired differences.
        protocol: What was run (methods, ratios, seeds, data root, overrides, command), stored as is.
        title: Markdown title.
        methods: The grid's methods: with them, the report puts them beside the paper's component ablation
            at ``protocol['ratios']``, and those with a control beside their paired difference to it.

    Returns:
        Paths written: ``json``, ``markdown``, ``plots``; and ``paper_table`` and ``steps_table``, the Markdown
        lines of the table beside the paper's ablation and of the differences to the controls (empty without
        ``methods``).
    """
    summary = summarize(results, class_names, baseline, methods)
    notes = [
        f'{len(results)} runs; numbers on the test scenes, which nothing is selected on; the best checkpoint '
        'is selected on the validation scenes.', f'Command: `{protocol.get("command", "")}`'
    ]
    json_path, md_path = osp.join(out_dir, 'results.json'), osp.join(out_dir, 'results.md')
    plots = plot_protocol_curves(results, out_dir)
    write_json_atomic(json_path, dict(protocol=protocol, summary=summary, runs=results), indent=2)
    paper_table = paper_ablation_table(summary, methods, protocol['ratios']) if methods else []
    steps_table = control_table(summary, methods, protocol['ratios'])
    write_text_atomic(
        md_path, markdown_report(summary, class_names, title, notes,
                                 (steps_table, paper_table, training_table(results))))
    return dict(json=json_path, markdown=md_path, plots=plots, paper_table=paper_table, steps_table=steps_table)
