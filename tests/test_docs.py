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
from typing import NamedTuple, Optional

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"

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
        return f"{self.page.relative_to(DOCS)}:{self.line}"


def pages() -> list[Path]:
    """The Markdown sources of the site, and the proposed README front page."""
    return sorted(path for path in DOCS.rglob("*.md") if "_build" not in path.relative_to(DOCS).parts)


def examples() -> list[Example]:
    found = []
    for page in pages():
        text = page.read_text(encoding="utf-8")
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
    assert {example.page.name for example in found} >= {"quickstart.md", "own_env.md", "a2d.md", "asym_ppo.md"}


def test_shrink_reaches_every_budget():
    assert shrink("model.learn(100_000, callback=cb)") == "model.learn(1, callback=cb)"
    assert shrink("model.learn(total_timesteps=int(2e5))") == "model.learn(1)"
    assert shrink("model.learn(config.n_timesteps)") == "model.learn(1)"
    assert shrink("A2D(p, env, n_steps=2048, batch_size=256)") == "A2D(p, env, n_steps=32, batch_size=32)"
    for example in examples():
        if ".learn(" in example.code:
            assert all(
                call.startswith(".learn(1") for call in re.findall(r"\.learn\([^,)]*", shrink(example.code))
            ), example.name


def test_not_run_blocks_are_few_and_justified():
    not_run = []
    for page in pages():
        text = page.read_text(encoding="utf-8")
        assert not _OTHER_PYTHON_FENCE.search(text), f"{page}: write Python examples as ```python blocks"
        lines = text.splitlines()
        for match in _NOT_RUN.finditer(text):
            line = text.count("\n", 0, match.start())
            before = [previous for previous in lines[:line] if previous.strip()]
            assert before and _NOT_RUN_REASON.match(before[-1].strip()), (
                f"{page.relative_to(DOCS)}:{line + 1}: a Python block that is not run needs a "
                "'<!-- not run: reason -->' line before it"
            )
            not_run.append(f"{page.relative_to(DOCS)}:{line + 1}")
    assert len(not_run) <= MAX_NOT_RUN, not_run


def missing_requirement(example: Example) -> Optional[str]:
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


@pytest.mark.parametrize("page", pages_with_examples(), ids=lambda page: str(page.relative_to(DOCS)))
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
            exec(code, {"__name__": "__main__"})  # noqa: S102
    if skipped:
        pytest.skip(f"ran the others; skipped {skipped}")


@pytest.mark.slow
def test_site_builds_without_warnings(tmp_path):
    for module in ("sphinx", "myst_parser", "sphinx_rtd_theme", "highway_env"):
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

    text = (DOCS / "guide" / "environments.md").read_text(encoding="utf-8")
    ids = [*a2d_envs.GRIDWORLD_IDS, *a2d_envs.DRIVING_IDS, *a2d_envs.EXTERNAL_IDS]
    assert [env_id for env_id in ids if f"`{env_id}`" not in text] == []
