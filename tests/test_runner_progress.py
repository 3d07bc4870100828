"""The ``run`` command's progress bar (:mod:`a2d_experiments.progress`): it moves while runs train, in this
process (``--workers 1``), in local workers and in jobs whose reports cannot reach the command (submitit's, read
through their progress files), and it counts runs done out of the command's runs and interactions done out of
theirs."""

import io
import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from typing import ClassVar

import pytest

from a2d_experiments import scheduler, storage
from a2d_experiments.backends import LocalProcessBackend, report_progress
from a2d_experiments.cli import main
from a2d_experiments.planning import RunSpec
from a2d_experiments.progress import RunsProgress
from a2d_experiments.scheduler import run_all
from a2d_experiments.training import Outcome

# The runner trains with one torch thread; a test that changes the count gets it back
pytestmark = pytest.mark.usefixtures("one_torch_thread")


class Recorder(RunsProgress):
    """The bar, written to a buffer, keeping ``(runs done, interactions)`` after every change."""

    made: ClassVar[list["Recorder"]] = []

    def __init__(self, budgets, **options):
        self.text = io.StringIO()
        self.states: list[tuple[int, int]] = []
        super().__init__(budgets, file=self.text, mininterval=0, miniters=1, **options)
        Recorder.made.append(self)

    def changed(self):
        self.states.append((self.runs_done, self.interactions))


@pytest.fixture
def bars(monkeypatch) -> list[Recorder]:
    """The bars the runner makes, each a :class:`Recorder`."""
    Recorder.made = []
    monkeypatch.setattr(scheduler, "RunsProgress", Recorder)
    return Recorder.made


def test_the_bar_moves_while_a_run_trains_in_this_process(tmp_path, bars):
    """``--workers 1``: the run trains in the command's process, and each of its rollouts moves the bar."""
    # Three PPO iterations of 8 envs x 256 steps, evaluated at the start and the end
    argv = ["run", "--env", "TigerDoor", "--methods", "rl_compact", "--budget", "6144", "--eval-freq", "6144"]
    argv += ["--eval-interactions", "400", "--final-eval-episodes", "10", "--set", "n_epochs=1", "--out", str(tmp_path)]
    assert main(argv)["trained"] == 1
    [bar] = bars
    assert bar.states == [(0, 2048), (0, 4096), (0, 6144), (1, 6144)]
    text = bar.text.getvalue()
    for shown in ("runs 0/1 done:", "2048/6144 interactions", "runs 1/1 done: 100%", "6144/6144 interactions"):
        assert shown in text, text


def _progress_row(interactions: int) -> list:
    """A progress row a TigerDoor run can have written (``storage.PROGRESS_COLUMNS``)."""
    seconds = interactions / 1000
    return [interactions, interactions, -54.0, 1.0, 20, -54.0, math.nan, math.nan, math.nan, seconds, seconds]


class JobsElsewhere:
    """A backend whose calls run where their reports cannot reach the command, as submitit's jobs on a cluster do:
    each job (a thread here) rewrites its attempt's ``progress.csv`` an evaluation at a time, waits each time until
    the command's bar shows it, and commits the run."""

    workers = 1
    reports_progress = False

    def __init__(self, bars: list[Recorder]) -> None:
        self.bars = bars
        self.pool = ThreadPoolExecutor(1)

    def submit(self, function, spec, expert_only):
        return self.pool.submit(self.job, spec)

    def listen(self, listener):
        pass  # nothing reaches it: the job neither reports nor shares the command's process as a job would

    def poll(self):
        pass

    def close(self, cancel=False):
        self.pool.shutdown(wait=True)

    def job(self, spec: RunSpec) -> Outcome:
        partial = storage.partial_folder(spec.folder)
        partial.mkdir(parents=True)
        rows = []
        for interactions in (0, 2048, 4096):
            rows.append(_progress_row(interactions))
            storage.write_progress(partial / storage.PROGRESS_FILE, rows)
            deadline = time.monotonic() + 20
            while self.bars[0].counted[str(spec.folder)] < interactions and time.monotonic() < deadline:
                time.sleep(0.05)
        storage.commit_run(partial, spec.folder, {"spec": asdict(spec)})
        return Outcome("trained", str(spec.folder), {})


def test_the_bar_follows_jobs_through_their_progress_files(tmp_path, bars, monkeypatch):
    """A job's reports cannot reach the command (``--backend submitit``): the bar moves with the evaluations its
    attempt writes, and counts the run's budget once it ends."""
    monkeypatch.setattr(scheduler, "PROGRESS_FILE_SECONDS", 0.0)
    specs = [RunSpec("TigerDoor", "rl_compact", seed, 4096, str(tmp_path)) for seed in (0, 1)]
    counts = run_all(specs, backend=JobsElsewhere(bars))
    assert counts["trained"] == 2
    [bar] = bars
    assert bar.states == [(0, 2048), (0, 4096), (1, 4096), (1, 6144), (1, 8192), (2, 8192)]
    assert "runs 2/2 done: 100%" in bar.text.getvalue() and "8192/8192 interactions" in bar.text.getvalue()


def test_a_run_counts_its_budget_once_whatever_reports_it():
    progress = RunsProgress({"a": 4096, "b": 2048}, file=io.StringIO())
    assert progress.bar.total == 6144 and progress.runs_total == 2
    progress.reported("a", 2048)
    progress.evaluated_at("a", 1024)  # an earlier evaluation of the same run: no step back
    progress.evaluated_at("a", None)  # its attempt has not evaluated yet
    assert progress.counted == {"a": 2048, "b": 0}
    progress.reported("a", 4096)  # a last rollout past the budget counts up to the budget
    progress.reported("elsewhere", 100)  # no run of this command's
    assert progress.counted == {"a": 4096, "b": 0} and progress.bar.n == 4096
    progress.evaluated_at("b", 1024)
    progress.run_done("b", "done b")  # however far it had come, an ended run counts its budget
    assert progress.counted == {"a": 4096, "b": 2048} and progress.bar.n == 6144
    assert progress.runs_done == 1 and progress.bar.desc == "runs 1/2 done"
    progress.close()


def report_twice(folder: str) -> str:
    """What a local worker does: report its progress, twice (module-level, so the worker can import it)."""
    report_progress(folder, 100)
    report_progress(folder, 28)
    return folder


def test_local_workers_reports_reach_the_listener():
    backend = LocalProcessBackend(1)
    reports: list[tuple[str, int]] = []
    backend.listen(lambda folder, interactions: reports.append((folder, interactions)))
    try:
        handle = backend.submit(report_twice, "results/TigerDoor/rl_mdp/seed_0")
        assert handle.result(timeout=120) == "results/TigerDoor/rl_mdp/seed_0"
        deadline = time.monotonic() + 10
        while len(reports) < 2 and time.monotonic() < deadline:
            backend.poll()
            time.sleep(0.05)
    finally:
        backend.close()
    assert reports == [("results/TigerDoor/rl_mdp/seed_0", 100), ("results/TigerDoor/rl_mdp/seed_0", 28)]


def test_a_run_another_command_holds_is_deferred_without_a_worker(tmp_path, monkeypatch):
    """The command looks at a run's lock before it hands the run out, so a run that another command trains costs no
    worker (on a cluster: no job) until it is free."""
    monkeypatch.setattr(scheduler, "BUSY_RETRY_SECONDS", 0.2)
    spec = RunSpec("TigerDoor", "rl_compact", 0, 4096, str(tmp_path))
    submitted = []

    class Counting(JobsElsewhere):
        def submit(self, function, spec, expert_only):
            submitted.append(spec.folder)
            return super().submit(function, spec, expert_only)

    held, release = threading.Event(), threading.Event()

    def other_command() -> None:
        with storage.locked(spec.folder):
            held.set()
            release.wait(30)
            partial = storage.partial_folder(spec.folder)
            partial.mkdir(parents=True)
            storage.write_progress(partial / storage.PROGRESS_FILE, [_progress_row(0), _progress_row(4096)])
            storage.commit_run(partial, spec.folder, {"spec": asdict(spec), "by": "the other command"})

    thread = threading.Thread(target=other_command)
    thread.start()
    held.wait(10)
    assert storage.is_locked(spec.folder)
    threading.Timer(1.0, release.set).start()
    counts = run_all([spec], backend=Counting([]))
    thread.join()
    assert counts["deferred"] >= 2 and counts["finished_elsewhere"] == 1 and submitted == []
    assert not storage.is_locked(spec.folder)
    assert not storage.is_locked(tmp_path / "TigerDoor" / "rl_compact" / "seed_1")  # no lock file: none made
    assert not storage.lock_path(tmp_path / "TigerDoor" / "rl_compact" / "seed_1").exists()
