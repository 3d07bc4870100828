"""The documentation: every Python example of its Markdown pages runs, and the site builds with warnings as errors.

Examples are the fenced blocks opened with exactly ```` ```python ````. Each runs on its own (a fresh namespace,
in a temporary folder), with its training budgets shrunk (:func:`shrink`): ``learn(...)``'s budget becomes one
iteration, and rollout lengths, evaluation frequencies and episode counts become small. A block that must not
run is written as a MyST ``{code-block} python`` directive right after a ``<!-- not run: reason -->`` comment;
:func:`test_not_run_blocks_are_few_and_justified` holds them to that.

    python -m pytest tests/test_docs.py -n 2
"""

import importlib.util
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import NamedTuple

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
#: The front page: not a page of the site, but its examples and commands are checked as the site's are
README = ROOT / "README.md"

#: A runnable example: a fence of exactly three backticks and the language ``python``
_EXAMPLE = re.compile(r"^```python[ \t]*\n(?P<code>.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)
#: A displayed, not run, Python block
_NOT_RUN = re.compile(r"^(?P<fence>`{3,}|:{3,})\{code-block\}[ \t]+(?:python|py)\b", re.MULTILINE)
_NOT_RUN_REASON = re.compile(r"^<!-- not run: \S.* -->$")
#: Python fences under another name would escape the examples' test
_OTHER_PYTHON_FENCE = re.compile(r"^`{3,}(?:py|python3|pycon|ipython)[ \t]*$", re.MULTILINE)
#: At most this many displayed-only Python blocks in the whole documentation
MAX_NOT_RUN = 4

#: Budget substitutions: (pattern, replacement). One iteration of learning (``learn`` runs whole rollouts until
#: the budget is reached, so a budget of 1 is exactly one), short rollouts, early and short evaluations.
BUDGETS = (
    (re.compile(r"\.learn\(\s*(?:total_timesteps\s*=\s*)?[^,()]+(?:\([^()]*\))?"), ".learn(1"),
    (re.compile(r"\bn_steps\s*=\s*[\d_]+"), "n_steps=32"),
    (re.compile(r"\bbatch_size\s*=\s*[\d_]+"), "batch_size=32"),
    (re.compile(r"\beval_freq\s*=\s*[\d_]+"), "eval_freq=16"),
    (re.compile(r"\bn_eval_episodes\s*=\s*[\d_]+"), "n_eval_episodes=2"),
)

#: Optional dependencies: an example that mentions the marker is skipped where the module is not installed
OPTIONAL = (
    (re.compile(r"minigrid|MiniGrid"), "minigrid"),
    (re.compile(r"OccludedPedestrian|a2d_envs\.driving|highway_env"), "highway_env"),
    (re.compile(r"sb3_a2d\.zoo|rl_zoo3"), "rl_zoo3"),
    (re.compile(r"\boptuna\b"), "optuna"),
)


class Example(NamedTuple):
    page: Path
    line: int
    code: str

    @property
    def name(self) -> str:
        return f"{shown(self.page)}:{self.line}"


def shown(page: Path) -> str:
    """How a page is named in messages: relative to ``docs/``, the README by its name."""
    return page.name if page == README else page.relative_to(DOCS).as_posix()


def _load_conf():
    """The Sphinx configuration module, for its :func:`resolve_conditionals` (the pages' ``<!-- if ... -->``)."""
    spec = importlib.util.spec_from_file_location("sb3_a2d_docs_conf", DOCS / "conf.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


CONF = _load_conf()


def page_text(page: Path) -> str:
    """A page's Markdown as the site builds it: the parts that do not apply to this version of the package left out."""
    return CONF.resolve_conditionals(page.read_text(encoding="utf-8"))


def pages() -> list[Path]:
    """The Markdown sources of the site, and the README; without the pages about a name the package does not have
    (they are not built either)."""
    left_out = {page for page in CONF.OPTIONAL_PAGES if page in CONF.exclude_patterns}
    site = [
        path
        for path in DOCS.rglob("*.md")
        if "_build" not in path.relative_to(DOCS).parts and path.relative_to(DOCS).as_posix() not in left_out
    ]
    return sorted([*site, README])


def examples() -> list[Example]:
    found = []
    for page in pages():
        text = page_text(page)
        for match in _EXAMPLE.finditer(text):
            found.append(Example(page, text.count("\n", 0, match.start()) + 1, match.group("code")))
    return found


def shrink(code: str) -> str:
    """``code`` with its budgets replaced by tiny ones (see :data:`BUDGETS`)."""
    for pattern, replacement in BUDGETS:
        code = pattern.sub(replacement, code)
    return code


def test_there_are_examples():
    found = examples()
    assert len(found) >= 15, [example.name for example in found]
    assert {example.page.name for example in found} >= {
        "quickstart.md",
        "own_env.md",
        "a2d.md",
        "asym_ppo.md",
        "README.md",
    }


def test_shrink_reaches_every_budget():
    assert shrink("model.learn(100_000, callback=cb)") == "model.learn(1, callback=cb)"
    assert shrink("model.learn(total_timesteps=int(2e5))") == "model.learn(1)"
    assert shrink("model.learn(config.n_timesteps)") == "model.learn(1)"
    assert shrink("A2D(p, env, n_steps=2048, batch_size=256)") == "A2D(p, env, n_steps=32, batch_size=32)"
    for example in examples():
        if ".learn(" in example.code:
            assert all(call.startswith(".learn(1") for call in re.findall(r"\.learn\([^,)]*", shrink(example.code))), (
                example.name
            )


def test_not_run_blocks_are_few_and_justified():
    not_run = []
    for page in pages():
        text = page_text(page)
        assert not _OTHER_PYTHON_FENCE.search(text), f"{page}: write Python examples as ```python blocks"
        lines = text.splitlines()
        for match in _NOT_RUN.finditer(text):
            line = text.count("\n", 0, match.start())
            before = [previous for previous in lines[:line] if previous.strip()]
            assert before and _NOT_RUN_REASON.match(before[-1].strip()), (
                f"{shown(page)}:{line + 1}: a Python block that is not run needs a "
                "'<!-- not run: reason -->' line before it"
            )
            not_run.append(f"{shown(page)}:{line + 1}")
    assert len(not_run) <= MAX_NOT_RUN, not_run


def missing_requirement(example: Example) -> str | None:
    """Why ``example`` cannot run here (an optional dependency it needs is missing), or ``None``."""
    for marker, module in OPTIONAL:
        if marker.search(example.code) and importlib.util.find_spec(module) is None:
            return f"needs {module}"
    if "A2DTRPO" in example.code:
        import sb3_a2d

        if not hasattr(sb3_a2d, "A2DTRPO"):
            return "sb3_a2d.A2DTRPO is not in this version of the package"
    return None


def pages_with_examples() -> list[Path]:
    return sorted({example.page for example in examples()})


@pytest.mark.parametrize("page", pages_with_examples(), ids=shown)
def test_examples_run(page, tmp_path, monkeypatch):
    """The page's examples, in order, each in a fresh namespace, in one folder (a later example may load what an
    earlier one saved)."""
    import torch

    torch.set_num_threads(1)
    monkeypatch.chdir(tmp_path)
    skipped = []
    for example in examples():
        if example.page != page:
            continue
        reason = missing_requirement(example)
        if reason is not None:
            skipped.append(f"{example.name} ({reason})")
            continue
        code = compile(shrink(example.code), example.name, "exec")
        with warnings.catch_warnings():
            # The examples' own warnings (a batch size that does not divide a shrunk rollout, say) are the budgets'
            warnings.simplefilter("ignore")
            exec(code, {"__name__": "__main__"})
    if skipped:
        pytest.skip(f"ran the others; skipped {skipped}")


@pytest.mark.slow
def test_site_builds_without_warnings(tmp_path):
    for module in ("sphinx", "myst_parser", "sphinx_rtd_theme", "highway_env", "rl_zoo3"):
        pytest.importorskip(module)
    html = tmp_path / "html"
    command = [
        sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
        "-d", str(tmp_path / "doctrees"), str(DOCS), str(html),
    ]  # fmt: skip
    completed = subprocess.run(
        command, cwd=ROOT, capture_output=True, text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"}
    )
    assert completed.returncode == 0, completed.stdout + completed.stderr
    # Every picture a page shows was copied into the site, those of the included reports too
    missing = []
    shown = 0
    for page in html.rglob("*.html"):
        for source in re.findall(r'<img [^>]*src="([^"]+)"', page.read_text(encoding="utf-8")):
            if "://" in source:
                continue
            shown += 1
            if not (page.parent / source).is_file():
                missing.append(f"{page.relative_to(html)}: {source}")
    assert not missing, missing
    assert shown >= 10
    for page in ("index", "guide/quickstart", "modules/a2d", "results/gridworld", "misc/changelog"):
        assert (html / f"{page}.html").is_file(), page


def test_environments_page_lists_every_registered_id():
    import a2d_envs

    text = page_text(DOCS / "guide" / "environments.md")
    ids = [*a2d_envs.GRIDWORLD_IDS, *a2d_envs.DRIVING_IDS, *getattr(a2d_envs, "MEMORY_IDS", {}), *a2d_envs.EXTERNAL_IDS]
    assert [env_id for env_id in ids if f"`{env_id}`" not in text] == []


#: A command line of the package's tools, with its continuation lines
_COMMAND = re.compile(r"python -m sb3_a2d\.(?P<tool>[a-z_.]+)(?P<args>(?:[^\n\\]|\\\n)*)")


def commands(tool_pattern: str) -> list[tuple[str, list[str]]]:
    """``(where, arguments)`` of every ``python -m sb3_a2d.<tool> ...`` command of the docs whose tool matches."""
    found = []
    for page in pages():
        text = page_text(page)
        for match in _COMMAND.finditer(text):
            if re.fullmatch(tool_pattern, match.group("tool")):
                line = text.count("\n", 0, match.start()) + 1
                arguments = match.group("args").replace("\\\n", " ").split("`")[0].split()
                found.append((f"{shown(page)}:{line}", arguments))
    return found


def option(arguments: list[str], name: str) -> list[str]:
    """The values after ``name`` up to the next option."""
    if name not in arguments:
        return []
    values = []
    for argument in arguments[arguments.index(name) + 1 :]:
        if argument.startswith("-") or argument in ("#", "&&", "|"):
            break
        values.append(argument)
    return values


def test_zoo_commands_name_existing_entries():
    """Every ``train``/``enjoy``/hub command of the docs names an algorithm and env the package has an entry for."""
    yaml = pytest.importorskip("yaml")
    entries = {path.stem: set(yaml.safe_load(path.read_text())) for path in (ROOT / "zoo_configs").glob("*.yml")}
    checked, wrong = 0, []
    for where, arguments in commands(r"train|enjoy|record_video|push_to_hub|load_from_hub"):
        algo, env = option(arguments, "--algo"), option(arguments, "--env")
        if not algo or not env or env[0].startswith("<"):
            continue
        checked += 1
        if algo[0] not in entries or env[0] not in entries[algo[0]]:
            wrong.append(f"{where}: --algo {algo[0]} --env {env[0]} has no entry in zoo_configs/{algo[0]}.yml")
    assert checked >= 10 and not wrong, wrong


def test_runner_commands_name_existing_suites_envs_and_methods():
    from sb3_a2d.experiments import FAMILIES

    checked, wrong = 0, []
    for where, arguments in commands(r"experiments"):
        if not arguments or arguments[0] != "run":
            continue
        suite = (option(arguments, "--suite") or ["gridworld"])[0]
        if "|" in suite:  # the synopsis: gridworld|driving|external
            continue
        family = FAMILIES.get(suite)
        if family is None:
            wrong.append(f"{where}: unknown suite {option(arguments, '--suite')}")
            continue
        checked += 1
        wrong += [
            f"{where}: no env {env} in {family.name}" for env in option(arguments, "--env") if env not in family.envs
        ]
        for methods in option(arguments, "--methods"):
            try:
                family.expand_methods(methods)
            except ValueError as error:
                wrong.append(f"{where}: {error}")
    assert checked >= 5 and not wrong, wrong


def test_docs_extra_is_the_requirements_file():
    """``pip install -e ".[docs]"`` (CI's ``.[all]``) installs what ``docs/requirements.txt`` lists."""
    listed = {
        line.strip()
        for line in (DOCS / "requirements.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    }
    extra = re.search(r"^extras_docs = \[(?P<items>[^\]]*)\]", (ROOT / "setup.py").read_text(), re.MULTILINE)
    assert extra is not None and set(re.findall(r'"([^"]+)"', extra.group("items"))) == listed
    assert "extras_docs" in re.search(r'"all": (?P<all>[^,]*(?:\n\s*\+[^,]*)*)', (ROOT / "setup.py").read_text())["all"]
    assert re.search(r"^python -m sphinx -W --keep-going .* docs ", (ROOT / ".ci" / "run").read_text(), re.MULTILINE)
