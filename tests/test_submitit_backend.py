"""The runner on submitit (``--backend submitit``): a tiny run as a job of submitit's local executor (a subprocess,
as a SLURM job would be) and of its debug executor (this process), resumable and recorded as the local backend's."""

import json
import signal
import time

import pytest
import torch as th

from sb3_a2d.experiments import storage
from sb3_a2d.experiments.backends import SubmititBackend, make_backend
from sb3_a2d.experiments.cli import main
from sb3_a2d.experiments.runner import RunSpec, run_parser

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


@pytest.fixture(params=["sigint handled", "sigint ignored"])
def sigint_disposition(request):
    """The command's SIGINT as in a terminal, or ignored as a POSIX shell sets it for a command started with ``&``
    (which its children inherit)."""
    previous = signal.getsignal(signal.SIGINT)
    if request.param == "sigint ignored":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    yield request.param
    signal.signal(signal.SIGINT, previous)


def test_cancel_stops_running_jobs(tmp_path, sigint_disposition):
    """A cut-short command cancels its jobs (the next command redoes their attempts), however it was started."""
    backend = SubmititBackend(tmp_path / "jobs", workers=1, cluster="local")
    start = time.monotonic()
    job = backend.submit(time.sleep, 60)
    time.sleep(1.0)
    # The command's own disposition is left as it was
    assert (signal.getsignal(signal.SIGINT) is signal.SIG_IGN) == (sigint_disposition == "sigint ignored")
    backend.close(cancel=True)
    while not job.done() and time.monotonic() - start < 20:
        time.sleep(0.2)
    assert job.done() and job.state == "INTERRUPTED" and time.monotonic() - start < 20
