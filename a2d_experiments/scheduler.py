"""Running many runs: :func:`run_all` hands a command's unfinished runs to a backend, in order, as many at once as
it has workers, and returns once every one of them is finished, by this command or by another.

Its steps, in order: damaged finished runs are moved aside (:func:`set_aside_damaged_runs`); the settings of the
finished ones are checked against the command's (:func:`check_finished_settings`); what is left to do becomes a
list of tasks (:func:`plan_tasks`: the unfinished runs, and the finished RL (MDP) runs whose expert an unfinished
run needs and is gone); and :class:`Schedule` hands the tasks out and collects them, with the progress bar
(:mod:`a2d_experiments.progress`).
"""

import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from a2d_experiments import storage
from a2d_experiments.backends import Backend, make_backend
from a2d_experiments.experts import expert_ready
from a2d_experiments.planning import RunSpec
from a2d_experiments.progress import RunsProgress
from a2d_experiments.training import execute, set_aside_if_damaged

#: Seconds between two looks of the scheduler at its runs
POLL_SECONDS = 0.2
#: Seconds before a run that another command holds is tried again
BUSY_RETRY_SECONDS = 2.0
#: Seconds between two reads of the progress files of runs whose reports cannot reach the command (submitit's jobs)
PROGRESS_FILE_SECONDS = 5.0


@dataclass
class Task:
    """One thing for a worker to do: train ``spec`` (or, with ``expert_only``, remake its expert).

    :param order: Its place in the command's order, kept when it is deferred
    :param not_before: ``time.monotonic()`` before which it is not tried again (a run another command holds)
    """

    spec: RunSpec
    expert_only: bool
    order: int
    not_before: float = 0.0


def set_aside_damaged_runs(specs: list[RunSpec]) -> int:
    """Move every damaged finished run of ``specs`` aside, under its lock, saying so (a run that another command
    holds is left to it: it checks the run under the lock as :func:`a2d_experiments.training.execute` does).

    :return: how many were moved aside
    """
    damaged = 0
    for spec in specs:
        if spec.damage():
            try:
                with storage.locked(spec.folder):
                    damaged += set_aside_if_damaged(spec)
            except storage.RunBusy:
                pass
    return damaged


def check_finished_settings(specs: list[RunSpec], sound: dict[Path, bool]) -> None:
    """Refuse the command if a finished run was made with other settings than its own.

    :param sound: Run folder -> whether it is finished and sound
    :raises SystemExit: naming the run and the differing settings (:meth:`RunSpec.check_recorded_settings`)
    """
    for spec in specs:
        if sound[spec.folder]:
            spec.check_recorded_settings()


def plan_tasks(specs: list[RunSpec], sound: dict[Path, bool]) -> list[Task]:
    """The tasks of ``specs``, in their order: every run that is not finished and sound, and every finished RL (MDP)
    run whose expert an unfinished run needs but is not there (model files are not kept with results)."""
    wanted = {spec.expert_folder for spec in specs if spec.needs_expert and not sound[spec.folder]}
    tasks: list[Task] = []
    for spec in specs:
        if not sound[spec.folder]:
            tasks.append(Task(spec, False, len(tasks)))
        elif spec.saves_expert and storage.expert_folder(spec.folder) in wanted and not expert_ready(spec):
            tasks.append(Task(spec, True, len(tasks)))
    return tasks


class Schedule:
    """Hands ``tasks`` to ``backend`` in their order, as workers are free, and collects what becomes of them.

    A run that waits for its RL (MDP) expert is handed out as soon as that expert is committed, ahead of every later
    run; a run that another command holds (its lock, looked at before it is handed out, or found by the worker) is
    tried again after :data:`BUSY_RETRY_SECONDS`; a run found finished meanwhile (by another command) is counted,
    its settings checked.

    :param tasks: The tasks, in order
    :param backend: Where they run
    :param counts: The command's counts, updated: ``trained``, ``experts``, ``finished_elsewhere``,
        ``experts_elsewhere``, ``deferred``
    """

    def __init__(self, tasks: list[Task], backend: Backend, counts: Counter) -> None:
        self.backend = backend
        self.counts = counts
        self.waiting = list(tasks)
        self.pending: list[tuple[Any, Task]] = []
        self.failures: list[str] = []
        self.progress = RunsProgress({str(task.spec.folder): task.spec.budget or 0 for task in tasks})
        self._next_file_read = 0.0

    def run(self) -> list[str]:
        """Run every task; on any exit (an exception, Ctrl-C) the backend is closed, cancelling what still runs.

        :return: the failures, one line each (the other runs are kept)
        """
        completed = False
        self.backend.listen(self.progress.reported)
        try:
            while self.waiting or self.pending:
                self.hand_out()
                finished_any = self.collect()
                self.follow_progress()
                if not finished_any:
                    time.sleep(POLL_SECONDS)
            completed = True
        finally:
            # Interrupted (Ctrl-C, an error here): cancel the runs not started, so that no worker outlives the command
            self.backend.close(cancel=not completed)
            self.progress.close()
        return self.failures

    def live(self, folder: Path) -> bool:
        """Whether this command still has a task for the run of ``folder``."""
        return any(task.spec.folder == folder for task in self.waiting) or any(
            task.spec.folder == folder for _, task in self.pending
        )

    def hand_out(self) -> None:
        """Submit the waiting tasks that may start, in order, while a worker is free."""
        now = time.monotonic()
        for task in list(self.waiting):
            if len(self.pending) >= self.backend.workers:
                break
            if task.not_before > now:
                continue
            spec = task.spec
            if not task.expert_only and spec.sound:
                self.waiting.remove(task)  # another command finished it since this one planned it
                self.found_finished(task)
                continue
            if spec.needs_expert and not expert_ready(spec):
                if not self.live(spec.expert_spec().folder):
                    self.waiting.remove(task)
                    self.failures.append(
                        f"{spec.folder}: no RL (MDP) expert with this run's settings at {spec.expert_folder}"
                    )
                continue
            if storage.is_locked(spec.folder):
                # Another command trains it: tried again later, without a worker (or a cluster job) to find that out
                self.defer(task, in_place=True)
                continue
            self.waiting.remove(task)
            self.pending.append((self.backend.submit(execute, spec, task.expert_only), task))

    def collect(self) -> bool:
        """Take in the tasks whose calls have ended.

        :return: whether any had
        """
        finished_any = False
        for handle, task in list(self.pending):
            if not handle.done():
                continue
            self.pending.remove((handle, task))
            finished_any = True
            try:
                outcome = handle.result()
            except Exception as error:
                self.failures.append(f"{task.spec.folder}: {type(error).__name__}: {error}")
                if type(error).__name__ == "BrokenProcessPool":
                    # A worker died (out of memory, a signal): the pool takes no more runs
                    self.failures += [f"{other.spec.folder}: not started, {error}" for other in self.waiting]
                    self.waiting.clear()
                continue
            if outcome.status in ("busy", "no_expert"):
                self.defer(task)
            elif outcome.status == "finished":
                self.found_finished(task)
            else:
                self.counts["trained" if outcome.status == "trained" else "experts"] += 1
                spec = task.spec
                self.progress.run_done(str(spec.folder), f"done {spec.env}/{spec.method_folder}/seed {spec.seed}")
        return finished_any

    def defer(self, task: Task, in_place: bool = False) -> None:
        """Try ``task`` again later, in its place: another command holds its run, or its expert is not there yet.

        :param in_place: Whether it is still among the waiting tasks (found held before it was handed out)
        """
        task.not_before = time.monotonic() + BUSY_RETRY_SECONDS
        if not in_place:
            self.waiting.append(task)
            self.waiting.sort(key=lambda other: other.order)
        self.counts["deferred"] += 1

    def found_finished(self, task: Task) -> None:
        """Count a task whose run (or expert) another command finished; refuse it if made with other settings."""
        self.progress.run_done(str(task.spec.folder))
        if task.expert_only:
            self.counts["experts_elsewhere"] += 1
            return
        try:
            task.spec.check_recorded_settings()
        except SystemExit as error:
            self.failures.append(str(error))
            return
        self.counts["finished_elsewhere"] += 1

    def follow_progress(self) -> None:
        """Move the bar with the runs' progress: the reports of local workers, or, where reports cannot reach this
        command (submitit's jobs), every :data:`PROGRESS_FILE_SECONDS` the progress files of the running attempts."""
        self.backend.poll()
        if self.backend.reports_progress or time.monotonic() < self._next_file_read:
            return
        self._next_file_read = time.monotonic() + PROGRESS_FILE_SECONDS
        for _, task in self.pending:
            self.progress.evaluated_at(str(task.spec.folder), storage.attempt_interactions(task.spec.folder))


def run_all(specs: list[RunSpec], workers: int = 1, backend: Backend | None = None) -> Counter:
    """Run every unfinished spec, in the given order, ``workers`` at a time; returns what was done.

    A run is handed to a worker only when one is free, so the order holds: a run that waits for its RL (MDP)
    expert goes ahead of every later run once that expert is committed. Finished runs are skipped once their
    recorded settings are checked against these; a finished run whose files are damaged is moved aside (a line
    says why, and where to) and trained again; a finished RL (MDP) run whose expert is gone is rerun up to its
    expert (its results kept) if an unfinished run needs it. A run that another command is training is tried
    again later: this command returns once every run is finished, by it or by the other.

    :param specs: The runs, in order
    :param workers: Runs at once (1: in this process)
    :param backend: Where they run (default: :func:`a2d_experiments.backends.make_backend`)
    :return: counts of ``trained``, ``skipped`` (finished before), ``finished_elsewhere`` (by another command
        meanwhile), ``experts`` (remade), ``damaged`` (finished runs moved aside, to be trained again),
        ``seconds`` (wall-clock)
    :raises RuntimeError: listing the runs that failed (the others are kept)
    """
    counts: Counter = Counter()
    damaged = set_aside_damaged_runs(specs)
    if damaged:
        counts["damaged"] = damaged
    sound = {spec.folder: spec.sound for spec in specs}
    check_finished_settings(specs, sound)
    tasks = plan_tasks(specs, sound)
    remade = sum(task.expert_only for task in tasks)
    counts["skipped"] = len(specs) - (len(tasks) - remade)
    if counts["skipped"]:
        print(f"Skipping {counts['skipped']} finished run(s)")
    if remade:
        print(f"Remaking the expert of {remade} finished RL (MDP) run(s) (model files are not kept with results)")
    if not tasks:
        counts["seconds"] = 0
        return counts
    start = time.perf_counter()
    backend = backend if backend is not None else make_backend(workers)
    failures = Schedule(tasks, backend, counts).run()
    counts["seconds"] = round(time.perf_counter() - start, 1)
    if failures:
        raise RuntimeError("Some runs failed (finished runs are kept; rerun to retry):\n" + "\n".join(failures))
    return counts
