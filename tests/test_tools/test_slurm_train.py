"""tools/slurm_train.sh requeues a preempted run (tools/train.py exit status 75): `scontrol requeue` inside
an sbatch job, which continues with --resume when slurm restarts it; srun again with --resume from a login
node; any other status passes through. srun and scontrol are stand-ins that record their calls."""
import os
import stat
import subprocess

from .semi_run_config import REPO_ROOT

SCRIPT = os.path.join(REPO_ROOT, 'tools', 'slurm_train.sh')
FAKE = '''#!/usr/bin/env bash
echo "$(basename "$0") $*" >> "$CALLS"
if [[ "$(basename "$0")" == srun ]]; then
    status=$(head -n 1 "$STATUSES"); sed -i 1d "$STATUSES"; exit "${status:-0}"
fi
exit "${SCONTROL_STATUS:-0}"
'''


def run_script(tmp_path, statuses, **environment) -> tuple:
    bin_dir = tmp_path / 'bin'
    bin_dir.mkdir(exist_ok=True)
    for name in ('srun', 'scontrol'):
        path = bin_dir / name
        path.write_text(FAKE)
        path.chmod(path.stat().st_mode | stat.S_IEXEC)
    calls, status_file = tmp_path / 'calls', tmp_path / 'statuses'
    calls.write_text('')
    status_file.write_text(''.join(f'{status}\n' for status in statuses))
    env = {key: value for key, value in os.environ.items() if not key.startswith('SLURM_')}
    env.update(
        PATH=f'{bin_dir}{os.pathsep}{os.environ["PATH"]}', CALLS=str(calls), STATUSES=str(status_file), **environment)
    result = subprocess.run(['bash', SCRIPT, 'gpu', 'job', 'config.py', 'work', '--amp'],
                            env=env,
                            capture_output=True,
                            text=True,
                            timeout=60)
    return result, calls.read_text().splitlines()


def test_preempted_run_outside_a_job_starts_again_with_resume(tmp_path) -> None:
    result, calls = run_script(tmp_path, [75, 75, 0])
    assert result.returncode == 0, result.stderr
    assert len(calls) == 3 and all(call.startswith('srun ') for call in calls)
    assert '--resume' not in calls[0] and calls[0].endswith('--launcher=slurm --amp')
    assert calls[1].endswith('--amp --resume') and calls[2].endswith('--amp --resume')


def test_preempted_sbatch_job_is_requeued_and_resumes_when_restarted(tmp_path) -> None:
    result, calls = run_script(tmp_path, [75], SLURM_JOB_ID='4242')
    assert result.returncode == 0, result.stderr
    assert calls[-1] == 'scontrol requeue 4242' and len(calls) == 2
    assert 'requeued' in result.stderr
    restarted, calls = run_script(tmp_path, [0], SLURM_JOB_ID='4242', SLURM_RESTART_COUNT='1')
    assert restarted.returncode == 0 and len(calls) == 1 and calls[0].endswith('--amp --resume')


def test_other_failures_and_requeue_off_pass_the_status_through(tmp_path) -> None:
    result, calls = run_script(tmp_path, [1])
    assert result.returncode == 1 and len(calls) == 1
    result, calls = run_script(tmp_path, [75], REQUEUE='0')
    assert result.returncode == 75 and len(calls) == 1


def test_requeue_gives_up_after_max_requeues(tmp_path) -> None:
    result, calls = run_script(tmp_path, [75, 75, 75], MAX_REQUEUES='2')
    assert result.returncode == 75 and len(calls) == 3
    assert 'more than MAX_REQUEUES=2' in result.stderr
