"""Run the Semi-BEVseg protocol: train and test a grid of methods x label ratios x seeds, then report.

Every run trains one config of configs/experiments/protocol/ (the method at the label ratio, the seed set by
randomness.seed) in its own work dir <work-dir>/<method>_<ratio>_seed<k>/, then tests its final and its
best-on-validation checkpoints on the test scenes. The protocol is resumable run by run: a run whose
test_metrics.json exists is skipped, a run with checkpoints resumes from the last one (mmengine resume), and
a work dir holding another config's run is refused. After every trained run and at the end the report is
rewritten: <work-dir>/results.json (every run: per-class test IoU of both checkpoints, validation and loss
curves), results.md (mean ± std over seeds, paired per-seed differences to sup-only, per-class IoU) and
curves_<ratio>.png; with --results-doc, the tables beside the paper's ablation and of what each step adds also
go into those documents.
The report covers every run finished in <work-dir> whose config this call would build (the same world,
schedule and subsets), also runs outside the grid asked for: a call for one run never drops the others.

Examples:
    # the whole grid (4 methods x 2 ratios x 3 seeds) on the protocol's world
    python tools/experiments/compare.py
    # a part of it, or in several sessions (each call picks up where the last stopped)
    python tools/experiments/compare.py --methods sup-only semibevseg --ratios 0.1 --seeds 0 --max-runs 1
    # a smoke run: 10 iterations, small validation and test subsets, on a small world
    python tools/experiments/compare.py --data-root /tmp/world --work-dir /tmp/protocol --iters 10 \
        --val-interval 5 --val-samples 6 --test-samples 6 --methods sup-only mean-teacher --ratios 0.1 --seeds 0
    # the report of what has finished, training nothing, and its tables copied into the results page and README
    python tools/experiments/compare.py --report-only --results-doc docs/results.md README.md
"""
import argparse
import os.path as osp
import shlex
import sys
import time
from typing import List, Sequence

from projects.SemiBEVSeg.semibevseg.experiments import (BASELINE_METHOD, DEFAULT_METHODS, DEFAULT_RATIOS, DEFAULT_SEEDS,
                                                        DOCUMENT_TABLES, PROTOCOL_METHODS, RESULT_FILE, ProtocolError,
                                                        RunOverrides, build_grid, check_results_document, check_world,
                                                        config_fingerprint, execute_run, finished_runs_outside,
                                                        recorded_precision, run_config, run_state, training_precision,
                                                        write_protocol_outputs, write_results_document_table)
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES

# The protocol's configs (configs/experiments/protocol/) are found relative to the repository.
REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))

DEFAULT_DATA_ROOT = 'data/synthetic-3way'
DEFAULT_WORK_DIR = 'work_dirs/protocol'


def parse_args(argv: Sequence[str] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split('\n')[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument(
        '--methods',
        nargs='*',
        default=list(DEFAULT_METHODS),
        help=f'methods of the grid, the baseline {BASELINE_METHOD!r} among them for the paired '
        f'differences (default: {" ".join(DEFAULT_METHODS)})')
    parser.add_argument(
        '--ratios',
        nargs='*',
        type=float,
        default=list(DEFAULT_RATIOS),
        help='label ratios (default: 0.05 0.1); each needs its split_labeled.py files in the world')
    parser.add_argument('--seeds', nargs='*', type=int, default=list(DEFAULT_SEEDS), help='seeds (default: 0 1 2)')
    parser.add_argument(
        '--data-root', default=DEFAULT_DATA_ROOT, help=f'the converted three-way world (default: {DEFAULT_DATA_ROOT})')
    parser.add_argument(
        '--work-dir', default=DEFAULT_WORK_DIR, help=f'one folder per run and the report (default: {DEFAULT_WORK_DIR})')
    parser.add_argument(
        '--iters',
        type=int,
        help='iterations per run instead of the configs\' (smoke runs); '
        'lr step and EMA horizon scale with it')
    parser.add_argument(
        '--val-interval', type=int, help='with --iters: validation and checkpoint interval '
        '(default: iters / 8)')
    parser.add_argument(
        '--val-samples',
        type=int,
        help='validate on this many images spread over the validation '
        'scenes (default: the configs\' subset)')
    parser.add_argument(
        '--test-samples',
        type=int,
        help='test on this many images spread over the test scenes '
        '(default: all of them)')
    parser.add_argument('--num-workers', type=int, help='dataloader workers (default: the configs\')')
    parser.add_argument(
        '--max-runs',
        type=int,
        help='stop after training this many runs (spread a grid over '
        'sessions); finished runs do not count')
    parser.add_argument('--dry-run', action='store_true', help='list the runs and their states, train nothing')
    parser.add_argument('--report-only', action='store_true', help='write the report of the finished runs only')
    parser.add_argument(
        '--results-doc',
        nargs='+',
        default=[],
        metavar='DOCUMENT',
        help='also write the tables beside the paper\'s ablation and of what each step adds into these Markdown '
        'documents, each between its "<!-- protocol-table: ... -->" and "<!-- /protocol-table -->" lines and its '
        'protocol-steps-table lines (e.g. docs/results.md README.md)')
    return parser.parse_args(argv)


def run_overrides(args: argparse.Namespace) -> RunOverrides:
    """What the command line changes in every run's config."""
    return RunOverrides(
        data_root=args.data_root,
        max_iters=args.iters,
        val_interval=args.val_interval,
        num_workers=args.num_workers,
        val_samples=args.val_samples,
        test_samples=args.test_samples)


def main(argv: Sequence[str] = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    try:
        run_protocol(args, argv)
    except ProtocolError as error:
        sys.exit(f'compare.py: error: {error}')


def run_protocol(args: argparse.Namespace, argv: List[str]) -> dict:
    """Check the input, run the grid run by run, write the report; returns the report's paths."""
    if args.iters is not None and args.iters < 1:
        raise ProtocolError(f'--iters must be at least 1, got {args.iters}')
    if args.val_interval is not None and args.iters is None:
        raise ProtocolError('--val-interval needs --iters (the configs set their own interval)')
    if args.max_runs is not None and args.max_runs < 0:
        raise ProtocolError(f'--max-runs must not be negative, got {args.max_runs}')
    runs = build_grid(args.methods, args.ratios, args.seeds, REPO_ROOT)
    counts = check_world(args.data_root, args.ratios)
    for document in args.results_doc:
        check_results_document(document)  # before any training, not after hours of it
    overrides = run_overrides(args)
    configs = {run.name: run_config(run, REPO_ROOT, osp.join(args.work_dir, run.name), overrides) for run in runs}
    states = {run.name: run_state(configs[run.name], config_fingerprint(configs[run.name])) for run in runs}
    print(f'[protocol] {len(runs)} runs ({len(args.methods)} methods x {len(args.ratios)} ratios x '
          f'{len(args.seeds)} seeds) on {args.data_root} ({counts["semibevseg_infos_train.json"]} train, '
          f'{counts["semibevseg_infos_val.json"]} val, {counts["semibevseg_infos_test.json"]} test images) '
          f'in {args.work_dir}; ' + ', '.join(f'{state}: {list(states.values()).count(state)}'
                                              for state in dict.fromkeys(states.values())))
    print('[protocol] this machine trains the grid\'s configs in ' +
          ', '.join(sorted({training_precision(cfg)[1]
                            for cfg in configs.values()})))
    outside, left_out = finished_runs_outside(runs, args.work_dir, REPO_ROOT, overrides)
    for reason in left_out:
        print(f'[protocol] not in the report: {reason}')
    if outside:
        print(f'[protocol] the report also covers the {len(outside)} runs finished in {args.work_dir} outside this '
              'grid: ' + ', '.join(run.name for run, _ in outside))
    if args.dry_run:
        for run in runs:
            precision = recorded_precision(configs[run.name].work_dir) if states[run.name] != 'new' else None
            print(
                f'  {run.name:<32} {states[run.name]:<9} {precision or "-":<9} {run.method.config_path(run.ratio, "")}')
        return {}
    # The report's grid: this call's, widened by the finished runs outside it.
    added_methods = {run.method.name for run, _ in outside} - set(args.methods)
    report_methods = [*args.methods, *(name for name in PROTOCOL_METHODS if name in added_methods)]
    report_ratios = sorted({*args.ratios, *(run.ratio for run, _ in outside)})
    report_seeds = sorted({*args.seeds, *(run.seed for run, _ in outside)})
    protocol = dict(
        methods=report_methods,
        ratios=report_ratios,
        seeds=report_seeds,
        data_root=args.data_root,
        work_dir=args.work_dir,
        iters=args.iters,
        val_interval=args.val_interval,
        val_samples=args.val_samples,
        test_samples=args.test_samples,
        images=counts,
        command='python tools/experiments/compare.py ' + ' '.join(shlex.quote(a) for a in argv))
    results, trained, started = [], 0, time.perf_counter()
    outside_results = [execute_run(run, cfg, log=lambda message: None) for run, cfg in outside]

    def reported() -> List[dict]:
        return sorted(
            results + outside_results,
            key=lambda result: (report_methods.index(result['method']), result['ratio'], result['seed']))

    for index, run in enumerate(runs, 1):
        finished = states[run.name] == 'finished'
        if not finished and (args.report_only or (args.max_runs is not None and trained >= args.max_runs)):
            continue
        print(f'[protocol {index}/{len(runs)} | {(time.perf_counter() - started) / 60:.1f} min] {run.name}: '
              f'{run.method.description}')
        results.append(execute_run(run, configs[run.name]))
        if not finished:
            trained += 1
            write_report(reported(), args.work_dir, protocol, args.results_doc)  # so far, after every trained run
    if not results and not outside_results:
        print(f'[protocol] no finished run in {args.work_dir} yet (a run is finished when its {RESULT_FILE} exists)')
        return {}
    outputs = write_report(reported(), args.work_dir, protocol, args.results_doc)
    missing = len(runs) - len(results)
    print(f'[protocol] {len(results)} of {len(runs)} runs finished' + (f' ({missing} to go: run the same command '
                                                                       'again)' if missing else '') +
          f'; report: {outputs["markdown"]}, {outputs["json"]}, ' + ', '.join(outputs['plots']))
    return outputs


def write_report(results: List[dict], work_dir: str, protocol: dict, results_docs: Sequence[str] = ()) -> dict:
    """The report of the runs finished so far (after every trained run and at the end), its tables beside the
    paper's ablation and of what each step adds also into each of ``results_docs``."""
    title = (f'Semi-BEVseg protocol: {", ".join(protocol["methods"])} at '
             f'{", ".join(f"{100 * r:g} %" for r in protocol["ratios"])} labels, seeds '
             f'{" ".join(map(str, protocol["seeds"]))}')
    methods = [PROTOCOL_METHODS[name] for name in protocol['methods']]
    outputs = write_protocol_outputs(results, work_dir, BEV_CLASSES, BASELINE_METHOD, protocol, title, methods)
    for document in results_docs:
        for name, output in DOCUMENT_TABLES.items():
            if write_results_document_table(document, outputs[output], name):
                print(f'[protocol] {document}: its {name} updated')
    return outputs


if __name__ == '__main__':
    main()
