"""The experiment runner under faults: concurrent commands, kills (of the command, in the commit window),
leftovers of killed attempts, stale experts, nonsensical numbers; provenance; the report's refusal of stale runs.

The subprocess tests start each command in a process group of its own, so that what it started can be found, and
cleaned up if a test fails, by that group alone.
"""

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
from dataclasses import asdict, replace
from pathlib import Path

import pytest
import torch

from a2d_experiments import runner, scheduler, storage
from a2d_experiments.backends import InProcessBackend
from a2d_experiments.cli import main
from a2d_experiments.families import FAMILIES
from a2d_experiments.provenance import jsonable
from a2d_experiments.report import check_stale
from a2d_experiments.runner import RunSpec, execute, expert_fingerprint, expert_ready, plan_runs, resolve, run_all

REPO = Path(__file__).resolve().parent.parent
#: One PPO iteration of 8 envs x 256 steps, evaluated before and after it: two progress rows
TINY = ["--budget", "2048", "--expert-budget", "1024", "--eval-freq", "1024", "--eval-interactions", "800"]
TINY += ["--final-eval-episodes", "10", "--set", "n_epochs=2"]
TINY_ROWS = 2
#: AIL's runs take no --set: their expert is frozen, so no epochs are run (and A2DTRPO, the gridworlds' A2D, has
#: n_critic_updates instead of n_epochs)
TINY_AIL = TINY[: TINY.index("--set")]
#: Seconds within which every process of a killed command must be gone
DEATH_SECONDS = 5.0


# ----- helpers -----


def proc_stat(pid: int):
    """``(state, ppid, pgrp)`` of a process from /proc, or ``None`` if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return fields[0], int(fields[1]), int(fields[2])


def live_processes():
    """pid -> (ppid, pgrp) of every live process (zombies, which only wait to be reaped, left out)."""
    processes = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            stat = proc_stat(int(entry.name))
            if stat is not None and stat[0] != "Z":
                processes[int(entry.name)] = stat[1:]
    return processes


def descendants(pid: int) -> set[int]:
    processes = live_processes()
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, (parent, _) in processes.items() if parent in frontier} - found
        found |= frontier
    return found


def survivors(pids: set[int], group: int) -> set[int]:
    """The live processes among ``pids`` or in process group ``group``."""
    return {pid for pid, (_, pgrp) in live_processes().items() if pid in pids or pgrp == group}


def start(argv: list[str], log: Path) -> subprocess.Popen:
    # Output to a file: a full pipe would block the command
    with open(log, "w") as file:
        return subprocess.Popen(argv, cwd=REPO, stdout=file, stderr=subprocess.STDOUT, start_new_session=True)


def kill_group(process: subprocess.Popen) -> None:
    """Clean up after a failed test: kill the process group this test started."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


def wait_for(condition, timeout: float, what: str, process: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None and not condition():
            raise AssertionError(f"the command ended ({process.returncode}) before {what}:\n{log.read_text()[-3000:]}")
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}:\n{log.read_text()[-3000:]}")
        time.sleep(0.1)


def rows_of(path: Path) -> int:
    return len(path.read_text().splitlines()) - 1 if path.is_file() else 0


def assert_complete(folder: Path, rows: int = TINY_ROWS) -> dict:
    """A finished run: its progress has every row, and is the progress its result.json describes."""
    result = json.loads((folder / "result.json").read_text())
    progress = (folder / "progress.csv").read_bytes()
    assert result["progress"]["rows"] == rows == len(progress.decode().splitlines()) - 1
    assert result["progress"]["sha256"] == hashlib.sha256(progress).hexdigest()
    assert not storage.partial_folder(folder).exists()
    return result


def fake_commit(spec: RunSpec) -> None:
    """Commit ``spec`` as another command would, without training."""
    partial = storage.partial_folder(spec.folder)
    partial.mkdir(parents=True, exist_ok=True)
    (partial / "progress.csv").write_text("interactions\n0\n")
    storage.commit_run(partial, spec.folder, {"spec": asdict(spec), "by": "the other command"})


def tiny_specs(out: Path, methods: str = "rl_compact", seeds: int = 1) -> list[RunSpec]:
    tiny = TINY_AIL if methods == "ail" else TINY
    argv = ["--env", "TigerDoor", "--methods", methods, "--seeds", str(seeds), "--out", str(out), *tiny]
    args = runner.run_parser().parse_args(argv)
    return plan_runs(args)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    """One tiny run, trained in this process."""
    out = tmp_path_factory.mktemp("finished") / "results"
    main(["run", "--env", "TigerDoor", "--methods", "rl_compact", "--out", str(out), *TINY])
    return out / "TigerDoor" / "rl_compact@n_epochs=2" / "seed_0"


# ----- a run is trained once, and only a complete one counts -----


def test_a_run_finished_after_planning_is_not_rerun(tmp_path):
    class OtherCommandFinishesFirst(InProcessBackend):
        """Another command commits each run between this command's plan and its worker's lock."""

        def submit(self, function, *args):
            fake_commit(args[0])
            return super().submit(function, *args)

    specs = tiny_specs(tmp_path, seeds=2)
    counts = run_all(specs, backend=OtherCommandFinishesFirst())
    assert counts["trained"] == 0 and counts["finished_elsewhere"] == 2
    for spec in specs:
        assert json.loads((spec.folder / "result.json").read_text())["by"] == "the other command"


def test_a_held_run_is_waited_for_and_not_rerun(tmp_path, monkeypatch):
    monkeypatch.setattr(scheduler, "BUSY_RETRY_SECONDS", 0.2)
    (spec,) = tiny_specs(tmp_path)
    held, release = threading.Event(), threading.Event()

    def other_command() -> None:
        with storage.locked(spec.folder):
            held.set()
            release.wait(30)
            fake_commit(spec)

    thread = threading.Thread(target=other_command)
    thread.start()
    held.wait(10)
    threading.Timer(1.0, release.set).start()
    counts = run_all([spec])
    thread.join()
    assert counts["deferred"] >= 1 and counts["trained"] == 0 and counts["finished_elsewhere"] == 1
    assert json.loads((spec.folder / "result.json").read_text())["by"] == "the other command"
    assert execute(spec).status == "finished"  # checked again under the lock


def test_leftovers_of_killed_attempts_are_redone_from_scratch(tmp_path):
    (spec,) = tiny_specs(tmp_path)
    partial = storage.partial_folder(spec.folder)
    partial.mkdir(parents=True)
    # An attempt killed in the commit window: whole-looking, never committed
    (partial / "progress.csv").write_text("interactions\n0\n")
    (partial / "result.json").write_text("{}")
    # A folder an old harness left without result.json, and a removal cut short
    spec.folder.mkdir()
    (spec.folder / "progress.csv").write_text("interactions\n0\n1\n2\n")
    aside = spec.folder.with_name(f"{spec.folder.name}.removing-1")
    aside.mkdir()
    assert storage.read_runs(tmp_path) == []
    counts = run_all([spec])
    assert counts["trained"] == 1
    assert_complete(spec.folder)
    assert not aside.exists()


def test_an_expert_is_used_only_whole_and_made_by_these_settings(tmp_path):
    rl_mdp, ail = tiny_specs(tmp_path, methods="ail")
    assert rl_mdp.method == "rl_mdp" and ail.method == "ail"
    folder = ail.expert_folder
    folder.mkdir(parents=True)
    (folder / "expert.json").write_text(json.dumps({"interactions": 2048, "fingerprint": "other settings"}))
    (folder / "expert.zip").write_bytes(b"")
    assert not expert_ready(ail)
    # Another expert budget is another expert
    assert expert_fingerprint(ail) != expert_fingerprint(replace(ail, expert_budget=2048))
    (folder / "expert.json").write_text(json.dumps({"interactions": 2048, "fingerprint": expert_fingerprint(ail)}))
    assert expert_ready(ail)
    (folder / "expert.zip").unlink()
    assert not expert_ready(ail)  # incomplete
    (folder / "expert.zip").write_bytes(b"")
    (folder / "expert.json").write_text(json.dumps({"interactions": 2048, "fingerprint": "other settings"}))
    with storage.locked(rl_mdp.folder):
        runner.remove_stale_expert(rl_mdp)
    assert not folder.exists()
    # AIL waits for the expert, never starts from a stale one
    assert execute(ail).status == "no_expert" and not ail.folder.exists()


# ----- nonsensical numbers -----


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("--budget", "0", "must be a positive integer, got 0: pass the interactions per run"),
        ("--budget", "-5", "must be a positive integer, got -5: pass the interactions per run"),
        ("--budget", "1e5", "takes an integer, got '1e5'"),
        ("--workers", "0", "must be a positive integer, got 0: pass the number of runs at once"),
        ("--seeds", "0", "must be a positive integer, got 0"),
        ("--first-seed", "-1", "must be an integer of at least 0, got -1"),
        ("--eval-freq", "0", "must be a positive integer, got 0"),
        ("--eval-episodes", "-1", "must be a positive integer, got -1"),
        ("--final-eval-episodes", "0", "must be a positive integer, got 0"),
        ("--expert-budget", "0", "must be a positive integer, got 0"),
    ],
)
def test_nonsensical_numbers_are_refused(tmp_path, capsys, option, value, message):
    with pytest.raises(SystemExit):
        main(["run", "--env", "TigerDoor", "--methods", "rl_compact", "--out", str(tmp_path), option, value])
    assert f"argument {option}: {message}" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_spec_without_interactions_is_refused(tmp_path):
    with pytest.raises(ValueError, match="budget=-5"):
        RunSpec("TigerDoor", "rl_compact", 0, budget=-5, out=str(tmp_path))
    with pytest.raises(ValueError, match="eval_freq=0"):
        RunSpec("TigerDoor", "rl_compact", 0, budget=2048, out=str(tmp_path), eval_freq=0)


# ----- provenance -----


def test_result_records_provenance_and_resolved_hyperparameters(finished_run):
    result = assert_complete(finished_run)
    for key in ("spec", "algo", "hyperparams", "env_settings", "env_registration", "run_arguments", "provenance"):
        assert key in result
    assert "progress" in result
    provenance = result["provenance"]
    for key in ("git_commit", "git_dirty", "package_version", "versions", "cpu_count", "started_at", "finished_at"):
        assert key in provenance
    for name in ("python", "torch", "stable-baselines3", "sb3-contrib", "rl-zoo3", "gymnasium", "numpy", "sb3-a2d"):
        assert name in provenance["versions"]
    assert provenance["cpu_count"] == os.cpu_count()
    # The processor and torch's kernels: the same seed gives the same numbers only on the same kernels
    assert provenance["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    if Path("/proc/cpuinfo").is_file():
        assert provenance["cpu"] and provenance["cpu"] in Path("/proc/cpuinfo").read_text()
    if shutil.which("git") and (REPO / ".git").exists():
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
        assert provenance["git_commit"] == head.strip() and isinstance(provenance["git_dirty"], bool)
    # What the model was built with, after rl-zoo's conversion, the --set override included
    assert result["algo"] == "ppo"
    assert result["hyperparams"] == jsonable(
        resolve("gridworld", "TigerDoor", "rl_compact", [("n_epochs", 2)]).hyperparams
    )
    assert result["hyperparams"]["n_epochs"] == 2
    assert result["hyperparams"]["learning_rate"] == "SimpleLinearSchedule(initial_value=0.0003)"
    assert result["env_settings"]["n_envs"] == 8
    assert result["env_settings"]["env_kwargs"] == {"observation_keys": ["compact"]}
    # And the constructor's defaults of every other argument (PPO's clip range, say), so that a changed default
    # shows as a changed setting
    assert result["defaults"]["clip_range"] == 0.2 and result["defaults"]["vf_coef"] == 0.5
    assert "n_epochs" not in result["defaults"] and not set(result["defaults"]) & set(result["hyperparams"])


def test_provenance_outside_a_checkout(monkeypatch):
    from a2d_experiments import provenance
    from sb3_a2d import __version__

    monkeypatch.setattr(provenance, "_git", lambda *arguments: None)
    provenance.git_state.cache_clear()
    try:
        recorded = provenance.provenance()
    finally:
        provenance.git_state.cache_clear()
    assert "git_commit" in recorded and recorded["git_commit"] is None and recorded["git_dirty"] is None
    assert "package_version" in recorded and recorded["package_version"] == __version__


# ----- the report refuses stale runs -----


def test_report_refuses_stale_runs(finished_run, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(finished_run.parent.parent, results / "TigerDoor")
    copied = results / "TigerDoor" / finished_run.parent.name / "seed_0"
    (copied.with_name("seed_0.lock")).unlink(missing_ok=True)
    report = ["report", "--suite", "gridworld", "--results", str(results), "--out", str(tmp_path / "report")]
    main(report)  # today's entries: not stale
    result = json.loads((copied / "result.json").read_text())

    def rewrite() -> None:
        (copied / "result.json").write_text(json.dumps(result))

    today = {key: result["hyperparams"][key] for key in ("gamma", "batch_size")}
    result["hyperparams"]["gamma"] = 0.5
    result["hyperparams"]["batch_size"] = 7
    rewrite()
    with pytest.raises(SystemExit, match=f"{copied}: batch_size, gamma\n.*--allow-stale"):
        main(report)

    def stale_then_unrecorded(field: str, key: str, value: object, message: str) -> None:
        """Another ``result[field][key]`` makes the run stale, named by ``message``; a run that recorded no
        ``field`` (made before runs recorded it) is compared without it."""
        result[field][key] = value
        rewrite()
        with pytest.raises(SystemExit, match=f"{copied}: {message}\n"):
            main(report)
        del result[field]
        rewrite()
        main(report)

    # A default that changed since the run is a changed setting too
    result["hyperparams"].update(today)
    stale_then_unrecorded("defaults", "clip_range", 0.1, "clip_range")
    # So is another registration of the env (what the package's ids pass their wrappers)
    assert result["env_registration"] == {
        "entry_point": "a2d_envs.gridworlds:TigerDoorEnv",
        "kwargs": {},
        "max_episode_steps": None,
    }
    stale_then_unrecorded("env_registration", "kwargs", {"slip_probability": 0.1}, "env.registration.kwargs")
    # And so is a default of the policy class, where a network's architecture is set
    assert result["policy_defaults"]["ortho_init"] is True
    stale_then_unrecorded("policy_defaults", "ortho_init", False, "policy.ortho_init")
    result["hyperparams"]["gamma"] = 0.5
    result["hyperparams"]["batch_size"] = 7
    rewrite()
    files = main([*report, "--allow-stale"])
    table = (tmp_path / "report" / "gridworld.md").read_text()
    assert tmp_path / "report" / "gridworld.md" in files
    assert "**1 run(s) are stale**" in table and "| RL (Compact), n_epochs=2 |" in table and "| 1/1 |" in table
    # A run that records no digest of its progress file was made before runs recorded one: stale
    del result["progress"]
    rewrite()
    with pytest.raises(SystemExit, match=f"{copied}: result.json records no digest of its progress.csv"):
        main([*report[:-2], "--out", str(tmp_path / "refused")])
    assert not (tmp_path / "refused").exists()


def test_a_changed_progress_file_is_damage_not_a_stale_run(finished_run, tmp_path, capsys):
    """A progress file that is not the one result.json records is damage (tests/test_runner_data.py): the run is
    named and left out, and the report refuses to draw nothing."""
    results = tmp_path / "results"
    shutil.copytree(finished_run.parent.parent, results / "TigerDoor")
    copied = results / "TigerDoor" / finished_run.parent.name / "seed_0"
    with open(copied / "progress.csv", "a") as file:
        file.write(",".join(["0"] * len(runner.PROGRESS_COLUMNS)) + "\n")
    report = ["report", "--suite", "gridworld", "--results", str(results), "--out", str(tmp_path / "report")]
    with pytest.raises(SystemExit, match=r"No runs under .*; 1 damaged run"):
        main(report)
    assert f"{copied}: progress.csv is not the one result.json records (2 rows" in capsys.readouterr().err


#: The committed results roots (under results/) and their suites
COMMITTED_RESULTS = [
    ("gridworld", "gridworld"),
    ("gridworld", "a2d_targets"),
    ("driving", "driving"),
    ("memory", "memory"),
    ("memory_driving", "memory_driving"),
    ("external", "external"),
]


@pytest.mark.parametrize("suite, root", COMMITTED_RESULTS, ids=[root for _, root in COMMITTED_RESULTS])
def test_committed_results_are_todays(suite, root):
    """Every committed run is sound (its files are what the runner writes, with values a run can produce), records
    its provenance and the constructors' defaults, and was made with the hyperparameters and defaults today's
    entries resolve to, so the report takes them without --allow-stale: a change of an entry or a default that the
    committed results do not follow fails here, naming the runs and the keys."""
    results = REPO / "results" / root
    if not results.is_dir():
        pytest.skip(f"no committed results/{root} in this checkout")
    runs, damaged = storage.scan_runs(results)
    assert not damaged, "damaged committed runs:\n" + "\n".join(map(str, damaged))
    assert len(runs) >= 10
    unrecorded = [
        run["folder"] for run in runs if not {"provenance", "hyperparams", "defaults"} <= set(run["result"] or {})
    ]
    assert not unrecorded, f"committed runs without provenance, hyperparameters or defaults: {unrecorded}"
    assert check_stale(runs, FAMILIES[suite], allow_stale=False) == 0


def _recorded_commits(value):
    """The ``git_commit`` values anywhere in a JSON document (a provenance record, or rows that hold one)."""
    if isinstance(value, dict):
        for key, item in value.items():
            if key == "git_commit" and isinstance(item, str):
                yield item
            else:
                yield from _recorded_commits(item)
    elif isinstance(value, list):
        for item in value:
            yield from _recorded_commits(item)


def _git(*args):
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True)


def test_committed_results_name_commits_of_this_history():
    """Every commit that a committed result records is in this checkout's history, so its code can be checked out:
    a result made on a branch that was later rebased, or never merged, names a commit that is gone."""
    if shutil.which("git") is None or _git("rev-parse", "--git-dir").returncode:
        pytest.skip("not a git checkout")
    if _git("rev-parse", "--is-shallow-repository").stdout.strip() == "true":
        pytest.skip("a shallow clone lacks the history")
    recorded: dict[str, list[Path]] = {}
    for path in sorted((REPO / "results").rglob("*.json*")):
        documents = path.read_text().splitlines() if path.suffix == ".jsonl" else [path.read_text()]
        for document in filter(str.strip, documents):
            for commit in _recorded_commits(json.loads(document)):
                recorded.setdefault(commit, []).append(path.relative_to(REPO))
    assert len(recorded) >= 2
    missing = {
        commit: files
        for commit, files in recorded.items()
        if _git("merge-base", "--is-ancestor", commit, "HEAD").returncode
    }
    assert not missing, (
        "results that record a commit outside this history (make them again from a commit of it): "
        + "; ".join(f"{commit[:7]}: {len(files)} file(s), such as {files[0]}" for commit, files in missing.items())
    )


# ----- kills -----


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="finds the command's processes through /proc")
def test_sigkill_of_the_command_kills_its_workers_and_a_rerun_finishes(tmp_path):
    out = tmp_path / "results"
    log = tmp_path / "command.log"
    argv = [sys.executable, "-m", "a2d_experiments", "run", "--env", "TigerDoor", "--methods", "rl_compact"]
    # Long enough to be training when it is killed
    argv += [
        "--seeds",
        "2",
        "--workers",
        "2",
        "--budget",
        "409600",
        "--eval-freq",
        "2048",
        "--eval-interactions",
        "800",
    ]
    argv += ["--out", str(out)]
    process = start(argv, log)
    try:
        partials = [storage.partial_folder(out / "TigerDoor" / "rl_compact" / f"seed_{seed}") for seed in (0, 1)]
        seen: set[int] = set()

        def both_training() -> bool:
            seen.update(descendants(process.pid))
            return all(rows_of(partial / "progress.csv") >= 1 for partial in partials)

        wait_for(both_training, 120, "both workers to train", process, log)
        seen.update(descendants(process.pid))
        assert len(seen) >= 2  # the two workers (and the resource tracker)
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
        deadline = time.monotonic() + DEATH_SECONDS
        while survivors(seen, process.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert survivors(seen, process.pid) == set(), "processes of the killed command survived it"
    finally:
        kill_group(process)
    # The locks died with the workers, the killed attempts are not runs, and a rerun finishes cleanly
    for seed in (0, 1):
        with storage.locked(out / "TigerDoor" / "rl_compact" / f"seed_{seed}"):
            pass
    assert storage.read_runs(out) == []
    tiny = [*TINY[: TINY.index("--set")]]
    main(["run", "--env", "TigerDoor", "--methods", "rl_compact", "--seeds", "2", "--out", str(out), *tiny])
    for seed in (0, 1):
        assert_complete(out / "TigerDoor" / "rl_compact" / f"seed_{seed}")


DRIVER = textwrap.dedent(
    """
    import sys
    import time
    from pathlib import Path

    from a2d_experiments import storage
    from a2d_experiments.cli import main

    marker, when = Path(sys.argv[1]), sys.argv[2]
    commit_folder = storage.commit_folder


    def paused_commit(partial, folder):
        # Runs only (not the RL (MDP) expert): stop just before, or just after, the rename that commits the run
        run = folder.name.startswith("seed_") and "." not in folder.name
        if run and when == "before":
            marker.write_text(when)
            time.sleep(600)
        commit_folder(partial, folder)
        if run and when == "after":
            marker.write_text(when)
            time.sleep(600)


    storage.commit_folder = paused_commit
    main(sys.argv[3:])
    """
)


@pytest.mark.slow
@pytest.mark.parametrize("when", ["before", "after"])
def test_kill_in_the_commit_window(tmp_path, capsys, when):
    out = tmp_path / "results"
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    marker = tmp_path / "marker"
    command = ["run", "--env", "TigerDoor", "--methods", "rl_compact", "--out", str(out), *TINY]
    process = start([sys.executable, str(driver), str(marker), when, *command], tmp_path / "command.log")
    try:
        wait_for(marker.exists, 120, "the commit window", process, tmp_path / "command.log")
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
    finally:
        kill_group(process)
    folder = out / "TigerDoor" / "rl_compact@n_epochs=2" / "seed_0"
    capsys.readouterr()
    if when == "before":
        # The attempt had written everything, but is not a run until it is committed; the rerun redoes it
        assert not folder.exists() and (storage.partial_folder(folder) / "result.json").is_file()
        assert storage.read_runs(out) == []
        assert main(command)["trained"] == 1
        assert_complete(folder)
    else:
        # Committed: a finished run, left as it is by the rerun
        kept = (folder / "result.json").read_bytes()
        assert_complete(folder)
        counts = main(command)
        assert counts["trained"] == 0 and "Skipping 1 finished run(s)" in capsys.readouterr().out
        assert (folder / "result.json").read_bytes() == kept


@pytest.mark.slow
def test_two_commands_on_one_folder_train_each_run_once(tmp_path):
    out = tmp_path / "results"
    argv = [sys.executable, "-m", "a2d_experiments", "run", "--env", "TigerDoor", "--methods", "ail"]
    argv += ["--out", str(out), *TINY_AIL]
    logs = [tmp_path / f"command_{index}.log" for index in (0, 1)]
    processes = [start(argv, log) for log in logs]
    try:
        for process in processes:
            process.wait(timeout=300)
    finally:
        for process in processes:
            kill_group(process)
    outputs = [log.read_text() for log in logs]
    assert [process.returncode for process in processes] == [0, 0], outputs
    trained = [int(output.split(": trained ")[1].split(",")[0]) for output in outputs]
    # RL (MDP) and AIL: each trained by one command, never twice; both commands return with both runs finished
    assert sum(trained) == 2, outputs
    for method in ("rl_mdp", "ail"):
        assert_complete(out / "TigerDoor" / method / "seed_0")
