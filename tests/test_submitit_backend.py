"""The runner on submitit (``--backend submitit``): a tiny run as a job of submitit's local executor (a subprocess,
as a SLURM job would be) and of its debug executor (this process), resumable and recorded as the local backend's;
and the cluster recipe of docs/guide/experiments.md ("A whole suite on a cluster") with the local executor: two
commands at once on one shared folder, and a command killed while its jobs run and started again.
"""

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import torch as th

from a2d_experiments import storage
from a2d_experiments.backends import make_backend
from a2d_experiments.cli import main
from a2d_experiments.runner import RunSpec, run_parser

pytest.importorskip("submitit")

#: One PPO iteration on the compact view
TINY = ["--env", "TigerDoor", "--methods", "rl_compact", "--budget", "2048", "--eval-freq", "2048",
        "--eval-interactions", "400", "--final-eval-episodes", "10"]  # fmt: skip


@pytest.fixture(autouse=True)
def one_torch_thread():
    threads = th.get_num_threads()
    yield
    th.set_num_threads(threads)


def _check_run(out, device="cpu"):
    folder = out / "TigerDoor" / "rl_compact" / "seed_0"
    result = json.loads((folder / storage.RESULT_FILE).read_text())
    assert result["own_interactions"] == 2048 and result["final_trainee_episodes"] == 10
    assert result["spec"]["device"] == device and result["provenance"]["git_commit"] is not None
    assert (folder / "evaluations.npz").is_file()
    assert not list(out.glob("**/*.partial"))
    return folder


@pytest.mark.slow
def test_a_run_as_a_local_submitit_job(tmp_path, capsys):
    out, jobs = tmp_path / "shared" / "results", tmp_path / "shared" / "jobs"
    main(["run", *TINY, "--out", str(out), "--backend", "submitit", "--submitit-cluster", "local",
          "--submitit-folder", str(jobs), "--timeout-min", "10"])  # fmt: skip
    folder = _check_run(out)
    assert list(jobs.glob("*_submission.sh")) or list(jobs.glob("*.pkl")) or list(jobs.iterdir())  # submitit's files
    # Resumable as with the local backend: the finished run is skipped, untouched
    stamp = (folder / storage.RESULT_FILE).stat().st_mtime_ns
    capsys.readouterr()
    main(["run", *TINY, "--out", str(out), "--backend", "submitit", "--submitit-cluster", "local",
          "--submitit-folder", str(jobs)])  # fmt: skip
    assert "Skipping 1 finished run(s)" in capsys.readouterr().out
    assert (folder / storage.RESULT_FILE).stat().st_mtime_ns == stamp


def test_a_run_as_a_debug_submitit_job(tmp_path):
    out = tmp_path / "results"
    main(["run", *TINY, "--out", str(out), "--backend", "submitit", "--submitit-cluster", "debug"])
    _check_run(out)
    assert (out / ".submitit").is_dir()  # the default job folder, beside the runs


def test_backend_options():
    args = run_parser().parse_args(["--backend", "submitit", "--gpus-per-node", "1", "--device", "cuda"])
    assert args.backend == "submitit" and args.gpus_per_node == 1 and args.device == "cuda"
    with pytest.raises(ValueError, match="device 'gpu' is not"):
        RunSpec("TigerDoor", "rl_compact", 0, 2048, "out", device="gpu")
    with pytest.raises(ValueError, match="needs a folder"):
        make_backend(1, "submitit")
    with pytest.raises(ValueError, match="unknown backend"):
        make_backend(1, "ray")


#: The command of :func:`test_cancel_stops_running_jobs`, run in a process (and a process group) of its own, which sets
#: its SIGINT disposition itself first (``sys.argv[1]``): handled, as Python sets it in a terminal, or ignored, as a
#: POSIX shell leaves it for a command started with ``&`` (which its children inherit). It prints what the test checks,
#: as JSON; where the cancel failed, it ends its job with the group they share (itself included)
CANCEL_COMMAND = """
import json, os, signal, sys, time

handler = signal.SIG_IGN if sys.argv[1] == "sigint ignored" else signal.default_int_handler
signal.signal(signal.SIGINT, handler)

from a2d_experiments.backends import SubmititBackend

backend = SubmititBackend(sys.argv[2], workers=1, cluster="local")
start = time.monotonic()
job = backend.submit(time.sleep, 60)
try:
    time.sleep(1.0)
    kept = signal.getsignal(signal.SIGINT) is handler
    backend.close(cancel=True)
    while not job.done() and time.monotonic() - start < 20:
        time.sleep(0.2)
    seconds = time.monotonic() - start
    print(json.dumps({"kept": kept, "done": job.done(), "state": job.state, "seconds": seconds}), flush=True)
finally:
    if not job.done():
        os.killpg(0, signal.SIGKILL)
"""


@pytest.mark.parametrize("sigint_disposition", ["sigint handled", "sigint ignored"])
def test_cancel_stops_running_jobs(tmp_path, sigint_disposition):
    """A cut-short command cancels its jobs (the next command redoes their attempts), however it was started.

    The command is a process of its own that sets its SIGINT disposition itself, so the test depends neither on how
    pytest was started (from a terminal, as a background job, in CI) nor changes pytest's own disposition.
    """
    command = [sys.executable, "-c", CANCEL_COMMAND, sigint_disposition, str(tmp_path / "jobs")]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        stdout, stderr = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)  # the command is alive, so the group is still its own
        process.communicate()
        raise
    lines = stdout.strip().splitlines()
    outcome = json.loads(lines[-1]) if lines else None
    assert process.returncode == 0 and outcome is not None, (outcome, stderr)
    # The command's own disposition is left as it was
    assert outcome["kept"], outcome
    assert outcome["done"] and outcome["state"] == "INTERRUPTED" and outcome["seconds"] < 20, outcome


# ----- a whole suite on a cluster: the recipe, with the local executor -----

REPO = Path(__file__).resolve().parent.parent
#: A tiny suite: RL (MDP), the AIL run that starts from its expert, and RL (Compact); one seed
SUITE = ["--env", "TigerDoor", "--methods", "ail,rl_compact", "--budget", "4096", "--expert-budget", "1024",
         "--eval-freq", "2048", "--eval-interactions", "400", "--final-eval-episodes", "10"]  # fmt: skip
SUITE_RUNS = ("rl_mdp", "ail", "rl_compact")


def _run_command(shared: Path) -> list[str]:
    """The recipe's command: results and job files on the shared filesystem, a job per run."""
    return [sys.executable, "-m", "a2d_experiments", "run", *SUITE, "--workers", "2",
            "--out", str(shared / "results"), "--backend", "submitit", "--submitit-cluster", "local",
            "--submitit-folder", str(shared / "jobs"), "--timeout-min", "10"]  # fmt: skip


def _start(argv: list[str], log: Path) -> subprocess.Popen:
    # A process group of its own, which its job processes join, so that a failed test can end them all
    with open(log, "w") as file:
        return subprocess.Popen(argv, cwd=REPO, stdout=file, stderr=subprocess.STDOUT, start_new_session=True)


def _end_group(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


def _job_outcomes(jobs: Path) -> Counter:
    """``(status, run folder name) -> jobs`` over every job that ran, from the results submitit's jobs left."""
    from submitit.core.utils import pickle_load

    outcomes: Counter = Counter()
    for path in sorted(jobs.glob("*_result.pkl")):
        kind, outcome = pickle_load(path)
        assert kind == "success", (path, outcome)
        outcomes[(outcome.status, Path(outcome.folder).parent.name)] += 1
    return outcomes


def _check_suite(shared: Path, tmp_path: Path) -> Counter:
    """Every run of the suite finished, trained by exactly one job, and listed by the report."""
    out = shared / "results"
    for method in SUITE_RUNS:
        result = json.loads((out / "TigerDoor" / method / "seed_0" / storage.RESULT_FILE).read_text())
        assert result["own_interactions"] == 4096 and result["provenance"]["git_commit"] is not None
    assert not list(out.glob("**/*.partial"))
    outcomes = _job_outcomes(shared / "jobs")
    trained = {method: outcomes[("trained", method)] for method in SUITE_RUNS}
    assert trained == dict.fromkeys(SUITE_RUNS, 1), outcomes
    main(["report", "--suite", "gridworld", "--results", str(out), "--out", str(tmp_path / "report")])
    table = (tmp_path / "report" / "gridworld.md").read_text()
    for label in ("RL (MDP)", "AIL", "RL (Compact)"):
        assert f"| TigerDoor | {label} |" in table, table
    return outcomes


def _summary(log: str) -> dict[str, int]:
    """The counts a command prints last: ``trained N, M finished before, K finished by another command``."""
    line = next(line for line in reversed(log.splitlines()) if " run(s) in " in line)
    trained = int(line.split(": trained ")[1].split(",")[0])
    elsewhere = int(line.split(" finished before, ")[1].split(" finished by another")[0])
    return {"trained": trained, "finished_elsewhere": elsewhere}


@pytest.mark.slow
def test_two_commands_share_a_suite_through_submitit_jobs(tmp_path):
    """Two commands at once (two login shells, say) on one shared results root: each run is claimed by the first
    job that locks it and trained once; the other command waits for it, and both return with every run finished."""
    shared = tmp_path / "shared"
    logs = [tmp_path / f"command_{index}.log" for index in (0, 1)]
    processes = [_start(_run_command(shared), log) for log in logs]
    try:
        for process in processes:
            process.wait(timeout=480)
    finally:
        for process in processes:
            _end_group(process)
    outputs = [log.read_text() for log in logs]
    assert [process.returncode for process in processes] == [0, 0], outputs
    summaries = [_summary(output) for output in outputs]
    assert sum(summary["trained"] for summary in summaries) == len(SUITE_RUNS), outputs
    assert all(summary["trained"] + summary["finished_elsewhere"] == len(SUITE_RUNS) for summary in summaries)
    # The bar of each command counted every run of the suite, done by it or by the other
    assert all(f"runs {len(SUITE_RUNS)}/{len(SUITE_RUNS)} done: 100%" in output for output in outputs), outputs
    _check_suite(shared, tmp_path)


@pytest.mark.slow
def test_a_killed_command_is_started_again_and_waits_for_its_jobs(tmp_path, capsys):
    """The command dies (a login node's session ends) while its jobs train: the jobs go on, as a cluster's do; the
    command started again waits for the runs they hold, trains what was never handed out, and trains nothing twice."""
    shared = tmp_path / "shared"
    log = tmp_path / "killed.log"
    process = _start(_run_command(shared), log)
    try:
        partial = storage.partial_folder(shared / "results" / "TigerDoor" / "rl_mdp" / "seed_0")
        deadline = time.monotonic() + 300
        while not (partial / storage.PROGRESS_FILE).is_file():  # a job has started training
            assert process.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.1)
        os.kill(process.pid, signal.SIGKILL)  # the command only: its jobs are left running
        process.wait()
        capsys.readouterr()
        counts = main(_run_command(shared)[3:])
    finally:
        _end_group(process)  # a job left behind by a failed test
    assert counts["trained"] + counts["finished_elsewhere"] == len(SUITE_RUNS), counts
    assert counts["finished_elsewhere"] >= 1, counts  # at least the run that was training when the command died
    _check_suite(shared, tmp_path)
