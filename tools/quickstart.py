"""The main job in one command: environment, synthetic nuScenes-format world, BEV labels and 10 % label split,
sup-only and Semi-BEVseg training with the CPU configs, evaluation of the final models, and a report folder
(per-class IoU side by side, training curves, BEV panels, metrics JSON).

Run it as ``bash tools/quickstart.sh [options]``, which creates ``.venv`` first when it is missing; this file
needs a Python with the pinned stack (stage 1 runs ``tools/setup_env.sh`` to bring it up to date).

Every option also reads an environment variable (the option wins); ``--tiny`` replaces those defaults by a
minimal setting.

Example:
    bash tools/quickstart.sh --tiny --out-dir /tmp/qs --data-root /tmp/qs/world   # smoke run, ~4 CPU-minutes
"""
import argparse
import os
import os.path as osp
import re
import shutil
import subprocess
import sys
import time
from collections import OrderedDict
from typing import Dict, List, NamedTuple, Optional, Sequence

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..'))
LABEL_RATIO = '0.1'
NUM_STAGES = 6
# Lines of the training / test logs shown on the console (the full logs go to files).
PROGRESS_PATTERN = re.compile(r'Iter\((train|val|test)\)|best checkpoint|Error|error:')
WORLD_STAMP = '.quickstart-world'
WORLD_PROGRESS_SECONDS = 15
REUSE_NOTE = ('A repeated run reuses the world (when generated with the same settings) and skips every run whose '
              'final checkpoint exists next to a copy of an identical config.')


class QuickstartMethod(NamedTuple):
    """A method the quickstart can train: its CPU config and the line announcing its run."""

    config: str
    description: str


# The CPU config of each method; all share the ResNet-18 PON, the data and the schedule.
METHODS: Dict[str, QuickstartMethod] = OrderedDict([
    ('sup-only',
     QuickstartMethod('configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py',
                      f'sup-only PON on the labeled {LABEL_RATIO} subset')),
    ('semibevseg',
     QuickstartMethod('configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
                      'Semi-BEVseg (Mean Teacher + consistency + conjoint rotation, its teacher evaluated)')),
    ('pi-model',
     QuickstartMethod('configs/baselines/pi-model_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
                      'Pi-Model (flip consistency, one network)')),
    ('mean-teacher',
     QuickstartMethod('configs/baselines/mean-teacher_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
                      'Mean Teacher (segmentation consistency, its teacher evaluated)')),
    ('cps',
     QuickstartMethod('configs/baselines/cps_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
                      'CPS (cross pseudo-supervision, network 1 evaluated)')),
    ('unimatch',
     QuickstartMethod('configs/baselines/unimatch_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
                      'UniMatch (weak-to-strong, two strong views + feature dropout)')),
])
DEFAULT_METHODS = 'sup-only semibevseg'

# The training precision of every run. float32 by default, as the protocol: with the paper's loss weights the
# consistency terms' gradient is ~1e-3 of the supervised one and bfloat16 autocast rounds most of it away, so a
# bfloat16 comparison would test the semi methods without most of what they add (docs/results.md).
QUICKSTART_PRECISIONS: Dict[str, str] = OrderedDict([
    ('float32', 'every run in float32, as the protocol compares methods'),
    ('auto', "each config's own setting, bfloat16 where the CPU has AMX / AVX512-BF16 (faster; not for "
     'comparing semi-supervised methods)'),
])


class WholeNumberOption(NamedTuple):
    """A whole-number option: the environment variable giving its default, the default, ``--tiny``'s value."""

    variable: str
    default: str
    tiny_default: Optional[str]
    help: str


# The values stay strings until argparse parses them, so a bad environment variable is refused like an option.
WHOLE_NUMBER_OPTIONS: Dict[str, WholeNumberOption] = OrderedDict([
    ('scenes', WholeNumberOption('QUICKSTART_SCENES', '8', '2', 'synthetic scenes (3/4 train, 1/4 val)')),
    ('samples_per_scene',
     WholeNumberOption('QUICKSTART_SAMPLES_PER_SCENE', '20', '6', 'keyframes per scene (x 6 cameras)')),
    ('iters', WholeNumberOption('QUICKSTART_ITERS', '200', '4', 'training iterations of each run')),
    ('val_interval',
     WholeNumberOption('QUICKSTART_VAL_INTERVAL', '50', '2', 'validation (teacher + student) every N iterations')),
    ('val_samples',
     WholeNumberOption('QUICKSTART_VAL_SAMPLES', '24', '6', 'validation images during training, '
                       'spread over the val scenes (0: all of them)')),
    ('test_samples',
     WholeNumberOption('QUICKSTART_TEST_SAMPLES', '0', '6',
                       'images of the final evaluation (0: the whole validation split)')),
    ('workers', WholeNumberOption('QUICKSTART_WORKERS', '2', None, 'processes generating the world and labels')),
    ('panels', WholeNumberOption('QUICKSTART_PANELS', '4', '2', 'comparison panels in the report')),
    ('seed', WholeNumberOption('QUICKSTART_SEED', '0', None, 'training seed of every run (randomness.seed)')),
])


def whole_number(text: str) -> int:
    """An argparse type: a non-negative integer written in digits."""
    if not re.fullmatch(r'[0-9]+', text):
        raise argparse.ArgumentTypeError(f"must be a whole number, got '{text}'")
    return int(text)


def build_parser(tiny: bool = False) -> argparse.ArgumentParser:
    """The command line; with ``tiny``, ``--tiny``'s values replace the defaults and environment variables.

    Args:
        tiny: Whether ``--tiny`` is on the command line.

    Returns:
        The parser.
    """
    parser = argparse.ArgumentParser(
        prog='tools/quickstart.sh',
        description=__doc__.split('\n\n')[0].replace('\n', ' '),
        epilog=REUSE_NOTE,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument(
        '--out-dir',
        default=os.environ.get('QUICKSTART_OUT_DIR', 'work_dirs/quickstart'),
        help='runs, configs and report/ (QUICKSTART_OUT_DIR)')
    parser.add_argument(
        '--data-root',
        default=os.environ.get('QUICKSTART_DATA_ROOT', 'data/synthetic-nuscenes'),
        help='the synthetic world (QUICKSTART_DATA_ROOT)')
    for dest, option in WHOLE_NUMBER_OPTIONS.items():
        if tiny and option.tiny_default is not None:
            default = option.tiny_default
        else:
            default = os.environ.get(option.variable, option.default)
        parser.add_argument(
            f'--{dest.replace("_", "-")}',
            dest=dest,
            type=whole_number,
            metavar='N',
            default=default,
            help=f'{option.help} ({option.variable})')
    parser.add_argument(
        '--methods',
        default=os.environ.get('QUICKSTART_METHODS', DEFAULT_METHODS),
        metavar='"A B ..."',
        help=f'runs to train and compare, the first is the baseline; any of {" ".join(METHODS)} '
        '(QUICKSTART_METHODS)')
    parser.add_argument(
        '--precision',
        choices=list(QUICKSTART_PRECISIONS),
        default=os.environ.get('QUICKSTART_PRECISION', 'float32'),
        help='; '.join(f'{name}: {meaning}'
                       for name, meaning in QUICKSTART_PRECISIONS.items()) + ' (QUICKSTART_PRECISION)')
    parser.add_argument(
        '--skip-setup',
        action='store_true',
        default=os.environ.get('QUICKSTART_SKIP_SETUP') == '1',
        help='do not run tools/setup_env.sh; use the python running this (QUICKSTART_SKIP_SETUP=1)')
    parser.add_argument(
        '--tiny',
        action='store_true',
        help='a minimal setting: 2 scenes x 6 keyframes, 4 iterations, validation every 2 on 6 images, '
        'the final evaluation on 6 images, 2 panels (other options still win)')
    return parser


def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    """Parse and check the options; a bad one exits with status 2 and a message naming it.

    Args:
        argv: The arguments; ``None``: ``sys.argv[1:]``.

    Returns:
        The options, ``methods`` as a list.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(tiny='--tiny' in argv)
    args = parser.parse_args(argv)
    if args.scenes < 2:
        parser.error('--scenes must be >= 2 (train and val scenes)')
    if args.iters < 1 or not 1 <= args.val_interval <= args.iters:
        parser.error(f'need --iters >= 1 and 1 <= --val-interval <= --iters, got --iters {args.iters} and '
                     f'--val-interval {args.val_interval}')
    methods = args.methods.split()
    if not methods:
        parser.error('--methods is empty')
    for name in methods:
        if name not in METHODS:
            parser.error(f"unknown method '{name}' in --methods (expected any of: {' '.join(METHODS)})")
    if len(set(methods)) != len(methods):
        parser.error(f'--methods names a method twice: {args.methods}')
    args.methods = methods
    return args


class Quickstart:
    """The six stages, printed with the time since the start.

    Args:
        args: The options of :func:`parse_args`.
    """

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.out_dir = args.out_dir
        self.data_root = args.data_root
        self.start = time.monotonic()

    def elapsed(self) -> str:
        """Minutes and seconds since the start, ``MM:SS``."""
        seconds = int(time.monotonic() - self.start)
        return f'{seconds // 60:02d}:{seconds % 60:02d}'

    def stage(self, number: int, text: str) -> None:
        """Print a stage header."""
        print(f'\n[quickstart {number}/{NUM_STAGES} | {self.elapsed()}] {text}', flush=True)

    def config_path(self, name: str) -> str:
        """The derived config a run trains and is evaluated from."""
        return osp.join(self.out_dir, 'configs', f'{name}.py')

    def checkpoint_path(self, name: str) -> str:
        """The final checkpoint of a run."""
        return osp.join(self.out_dir, name, f'iter_{self.args.iters}.pth')

    def run(self) -> None:
        """All stages; a failing step exits with status 1 after the last lines of its log."""
        self.set_up_environment()
        os.makedirs(self.out_dir, exist_ok=True)
        self.generate_world()
        self.convert_labels()
        self.write_configs()
        self.train()
        self.evaluate()
        self.report()
        print(f'\n[quickstart] finished in {self.elapsed()}; report in {osp.join(self.out_dir, "report")}')

    def set_up_environment(self) -> None:
        """Stage 1: ``tools/setup_env.sh`` brings the stack of ``.venv`` up to date (a no-op when it is)."""
        self.stage(1, 'environment')
        if self.args.skip_setup:
            print(f'    skipping tools/setup_env.sh; python: {sys.executable}', flush=True)
        else:
            run_or_exit(['bash', osp.join(REPO_ROOT, 'tools', 'setup_env.sh')], 'setting up the environment')

    def generate_world(self) -> None:
        """Stage 2: the synthetic world, unless one of the same settings (or not generated here) exists."""
        args = self.args
        self.stage(
            2, f'synthetic nuScenes-format world: {args.scenes} scenes x {args.samples_per_scene} keyframes '
            f'x 6 cameras -> {self.data_root}')
        stamp = osp.join(self.data_root, WORLD_STAMP)
        settings = f'scenes={args.scenes} samples_per_scene={args.samples_per_scene} seed=0'
        previous = read_text(stamp)
        if previous == settings:
            print(f'    reusing the world in {self.data_root} (same settings)')
            return
        if previous is None and osp.isfile(osp.join(self.data_root, 'v1.0-mini', 'scene.json')):
            print(f'    reusing the dataroot in {self.data_root}, which this script did not generate')
            print('    (to regenerate, delete it or pass --data-root)')
            return
        if previous is not None:
            print(f'    settings changed ({previous} -> {settings}): regenerating')
            shutil.rmtree(self.data_root)  # a folder this tool generated (it holds the stamp)
        log_path = osp.join(self.out_dir, 'create_world.log')
        command = tool_command('create_data.py', 'synthetic', '--out-dir', self.data_root, '--scenes', str(args.scenes),
                               '--samples-per-scene', str(args.samples_per_scene), '--workers', str(args.workers))
        total_images = args.scenes * args.samples_per_scene * 6
        with open(log_path, 'w') as log:
            process = subprocess.Popen(command, cwd=REPO_ROOT, stdout=log, stderr=subprocess.STDOUT)
            ticks = 0
            while process.poll() is None:  # progress every 15 s: camera images rendered so far
                time.sleep(1)
                ticks += 1
                if ticks % WORLD_PROGRESS_SECONDS == 0:
                    rendered = count_files(osp.join(self.data_root, 'samples'), '.jpg')
                    print(f'    {rendered} / {total_images} camera images rendered [{self.elapsed()}]', flush=True)
        if process.returncode != 0:
            fail(f'generating the world failed; last lines of {log_path}:', log_path, 20)
        with open(stamp, 'w') as handle:
            handle.write(settings + '\n')
        print(f'    done; summary in {log_path}')

    def convert_labels(self) -> None:
        """Stage 3: BEV labels and info files, and the labeled / unlabeled split of the train infos."""
        self.stage(3, f'BEV labels, info files and the {LABEL_RATIO} label split')
        run_or_exit(
            tool_command('create_data.py', 'nuscenes', '--root-path', self.data_root, '--version', 'v1.0-mini',
                         '--out-dir', self.data_root, '--workers', str(self.args.workers), '--no-progress'),
            'converting the labels',
            indent=True)
        run_or_exit(
            tool_command(
                osp.join('misc', 'split_labeled.py'), osp.join(self.data_root, 'semibevseg_infos_train.json'),
                '--ratios', LABEL_RATIO),
            'splitting the labels',
            indent=True)

    def write_configs(self) -> None:
        """One shortened config per run, written next to its outputs (the run can be repeated from it)."""
        # Imported here: parsing the options and stage 1 need no stack (setup_env.sh may be installing it).
        from projects.SemiBEVSeg.semibevseg.experiments.config_derivation import derive_short_run_config
        from projects.SemiBEVSeg.semibevseg.fileio import write_text_atomic

        args = self.args
        for name in args.methods:
            cfg_options = {'randomness.seed': args.seed}
            if args.precision != 'auto':
                cfg_options['optim_wrapper.dtype'] = args.precision
            if name == 'sup-only':
                cfg_options['train_dataloader.dataset.ann_file'] = \
                    f'semibevseg_infos_train_labeled-{LABEL_RATIO}.json'
            # One loader worker: a 400 x 300 sample loads in a few ms against seconds per CPU step, and
            # spare cores go to torch.
            try:
                cfg = derive_short_run_config(
                    osp.join(REPO_ROOT, METHODS[name].config),
                    self.data_root,
                    args.iters,
                    args.val_interval,
                    num_workers=1,
                    val_samples=args.val_samples,
                    test_samples=args.test_samples,
                    cfg_options=cfg_options)
            except ValueError as error:
                sys.exit(f'quickstart: error: deriving the {name} config: {error}')
            # The text Config.dump writes, replaced atomically: an interrupted write leaves no partial config.
            write_text_atomic(self.config_path(name), cfg.pretty_text)
            print(f'    wrote {self.config_path(name)}: {args.iters} iterations, validation every '
                  f'{args.val_interval}, data from {self.data_root}')

    def train(self) -> None:
        """Stage 4: every run, unless its final checkpoint exists beside a copy of the same config."""
        args = self.args
        self.stage(
            4, f'training {len(args.methods)} runs at {LABEL_RATIO} labels: {args.iters} iterations each, '
            f'validation every {args.val_interval}, seed {args.seed}')
        for index, name in enumerate(args.methods):
            print(f'  [{index + 1}/{len(args.methods)} | {self.elapsed()}] {METHODS[name].description}', flush=True)
            config, work_dir = self.config_path(name), osp.join(self.out_dir, name)
            trained_config = osp.join(work_dir, 'config.py')
            if osp.isfile(self.checkpoint_path(name)) and same_file_content(config, trained_config):
                print(f'    {name} is already trained with this config: {self.checkpoint_path(name)}')
                continue
            shutil.rmtree(work_dir, ignore_errors=True)
            os.makedirs(work_dir)
            run_logged(
                osp.join(self.out_dir, f'{name}.train.log'), tool_command('train.py', config, '--work-dir', work_dir))
            shutil.copyfile(config, trained_config)

    def evaluate(self) -> None:
        """Stage 5: every final model on the test split (the validation scenes)."""
        self.stage(5, 'evaluating the final models on the validation split')
        for name in self.args.methods:
            work_dir = osp.join(self.out_dir, name)
            run_logged(
                osp.join(self.out_dir, f'{name}.test.log'),
                tool_command('test.py', self.config_path(name), self.checkpoint_path(name), '--work-dir',
                             osp.join(work_dir, 'test'), '--out-metrics', osp.join(work_dir, 'test_metrics.json')))

    def report(self) -> None:
        """Stage 6: the report folder (``tools/analysis_tools/quickstart_report.py``)."""
        args = self.args
        self.stage(6, 'report')
        runs = []
        for name in args.methods:
            work_dir = osp.join(self.out_dir, name)
            runs += [
                '--run', name, work_dir,
                self.config_path(name),
                self.checkpoint_path(name),
                osp.join(work_dir, 'test_metrics.json')
            ]
        precision = 'float32' if args.precision == 'float32' else "each config's precision"
        title = (f'{" vs ".join(args.methods)}, {LABEL_RATIO} labels, {args.iters} iterations, seed {args.seed}, '
                 f'{precision}, synthetic world')
        run_or_exit(
            tool_command(
                osp.join('analysis_tools', 'quickstart_report.py'), '--out-dir', osp.join(self.out_dir, 'report'),
                '--num-panels', str(args.panels), '--title', title, *runs), 'writing the report')


def tool_command(tool: str, *args: str) -> List[str]:
    """A command running ``tools/<tool>`` with this python."""
    return [sys.executable, osp.join(REPO_ROOT, 'tools', tool), *args]


def read_text(path: str) -> Optional[str]:
    """The stripped content of a text file, ``None`` when there is none."""
    if not osp.isfile(path):
        return None
    with open(path) as handle:
        return handle.read().strip()


def count_files(root: str, suffix: str) -> int:
    """Files below ``root`` whose name ends with ``suffix`` (0 while ``root`` does not exist)."""
    return sum(name.endswith(suffix) for _, _, names in os.walk(root) for name in names)


def same_file_content(path: str, other: str) -> bool:
    """Whether both files exist with the same bytes."""
    if not (osp.isfile(path) and osp.isfile(other)):
        return False
    with open(path, 'rb') as first, open(other, 'rb') as second:
        return first.read() == second.read()


def fail(message: str, log_path: str, num_lines: int) -> None:
    """Exit with status 1 after ``message`` and the last lines of the log."""
    with open(log_path, errors='replace') as handle:
        tail = handle.readlines()[-num_lines:]
    sys.stderr.write(f'quickstart: error: {message}\n{"".join(tail)}')
    sys.exit(1)


def run_or_exit(command: List[str], what: str, indent: bool = False) -> None:
    """Run a short step with its output on the console (indented when asked); exit 1 when it fails."""
    process = subprocess.Popen(command, cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=None, text=True)
    for line in process.stdout:
        print(f'    {line}' if indent else line, end='', flush=True)
    if process.wait() != 0:
        sys.exit(f'quickstart: error: {what} failed: {" ".join(command)}')


def run_logged(log_path: str, command: List[str]) -> None:
    """Run a training or test step: its output goes to ``log_path``, the iteration and metric lines to the
    console; exit 1 with the log's last lines when it fails."""
    with open(log_path, 'w') as log:
        process = subprocess.Popen(
            command, cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors='replace')
        for line in process.stdout:
            log.write(line)
            if PROGRESS_PATTERN.search(line):
                print(f'    {line}', end='', flush=True)
    if process.wait() != 0:
        fail(f"'{' '.join(command)}' failed; last lines of {log_path}:", log_path, 30)


def main(argv: Optional[Sequence[str]] = None) -> None:
    """Parse the options and run the stages."""
    os.environ['PYTHONUNBUFFERED'] = '1'  # the child tools' lines reach the console as they come
    os.chdir(REPO_ROOT)  # relative paths are relative to the repository root, as in the README
    Quickstart(parse_args(argv)).run()


if __name__ == '__main__':
    main()
