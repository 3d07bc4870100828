"""The documentation: every Python example of its Markdown pages runs, and the site builds with warnings as errors.

Examples are the fenced blocks opened with exactly ```` ```python ````. Each runs on its own (a fresh namespace,
in a temporary folder), with its training budgets shrunk (:func:`shrink`): ``learn(...)``'s budget becomes one
iteration, and rollout lengths, evaluation frequencies and episode counts become small. A block that must not
run is written as a MyST ``{code-block} python`` directive right after a ``<!-- not run: reason -->`` comment;
:func:`test_not_run_blocks_are_few_and_justified` holds them to that, and
:func:`test_every_python_block_runs_or_says_why_not` fails on a Python block written any other way (another fence,
an indented fence, another code directive, an rST code block, a bare fence holding Python, a block in an included
file). The other blocks (``bash``, ``bibtex``, ...) are not run; the package's commands in them are checked for the
algorithms, envs, suites and methods they name (:func:`test_zoo_commands_name_existing_entries`,
:func:`test_runner_commands_name_existing_suites_envs_and_methods`).

    python -m pytest tests/test_docs.py -n 2
"""

import ast
import importlib.util
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
#: The front page: not a page of the site, but its examples and commands are checked as the site's are
README = ROOT / "README.md"
#: The repository's other page with examples and commands, checked as the site's are
CONTRIBUTING = ROOT / "CONTRIBUTING.md"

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
    (re.compile(r"[A-Za-z0-9]+P(-Noise[0-9.]+)?-v0|a2d_envs\.control|\bmujoco\b"), "mujoco"),
    (re.compile(r"PopGym-|a2d_envs\.popgym_tasks|\bpopgym\b"), "popgym"),
)


class Example(NamedTuple):
    page: Path
    line: int
    code: str

    @property
    def name(self) -> str:
        return f"{shown(self.page)}:{self.line}"


def shown(page: Path) -> str:
    """How a page is named in messages: relative to ``docs/``, the repository's own pages (README.md,
    CONTRIBUTING.md, an included file) relative to the repository."""
    return page.relative_to(DOCS).as_posix() if page.is_relative_to(DOCS) else page.relative_to(ROOT).as_posix()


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
    """The Markdown sources of the site, the README and CONTRIBUTING.md; without the pages about a name the package
    does not have (they are not built either)."""
    left_out = {page for page in CONF.OPTIONAL_PAGES if page in CONF.exclude_patterns}
    site = [
        path
        for path in DOCS.rglob("*.md")
        if "_build" not in path.relative_to(DOCS).parts and path.relative_to(DOCS).as_posix() not in left_out
    ]
    return sorted([*site, README, CONTRIBUTING])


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


# ----- every Python block is run or says why not -----

#: Info strings (or code directives' languages) that mean Python
PYTHON_LANGUAGES = frozenset({"python", "py", "python3", "py3", "pycon", "ipython", "ipython3"})
#: A fence's opening line: its indentation, its characters (backticks, tildes, MyST's colons) and its info string
_FENCE_OPEN = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,}|:{3,})(?P<info>.*)$")
#: MyST directives that show code, their argument the language
_CODE_DIRECTIVES = frozenset({"code-block", "code", "sourcecode", "code-cell"})
#: Directives whose content is not Markdown (no block to look for inside); the others' content is
_LITERAL_DIRECTIVES = _CODE_DIRECTIVES | {"eval-rst", "toctree", "include", "literalinclude", "math", "raw"}
#: Python shown by reStructuredText, in an ``{eval-rst}`` block
_RST_PYTHON = re.compile(
    r"^\s*\.\. (?:(?:code-block|code|sourcecode)::\s*(?:python|py|python3|pycon|ipython)\b|literalinclude::\s*\S+\.py\b"
    r"|testcode::|doctest::)",
    re.MULTILINE,
)
#: A page's ``{include}`` of another file (the reports, the changelog)
_INCLUDE_PATH = re.compile(r"^[ \t]*(?:`{3,}|:{3,})\{include\}[ \t]+(?P<path>\S+)", re.MULTILINE)


class Block(NamedTuple):
    """A fenced block of a page: where it opens (1-based line), how, and what it holds."""

    line: int
    indent: str
    fence: str
    info: str
    code: str


def fenced_blocks(text: str, first_line: int = 1) -> list[Block]:
    """Every fenced block of the Markdown ``text`` (CommonMark's backtick and tilde fences, MyST's colon fences), at
    any indentation, and the blocks inside directives whose content is Markdown (``{note}``, ...)."""
    lines = text.split("\n")
    found: list[Block] = []
    index = 0
    while index < len(lines):
        opening = _FENCE_OPEN.match(lines[index])
        if opening is None or (opening["fence"][0] == "`" and "`" in opening["info"]):
            index += 1
            continue
        fence, info = opening["fence"], opening["info"].strip()
        closing = re.compile(rf"^[ \t]*{re.escape(fence[0])}{{{len(fence)},}}[ \t]*$")
        end = next((later for later in range(index + 1, len(lines)) if closing.match(lines[later])), len(lines))
        code = "\n".join(lines[index + 1 : end])
        found.append(Block(first_line + index, opening["indent"], fence, info, code))
        directive = re.match(r"\{(?P<name>[\w:-]+)\}", info)
        if directive is not None and directive["name"] not in _LITERAL_DIRECTIVES:
            found += fenced_blocks(code, first_line + index + 1)
        index = end + 1
    return found


def _looks_like_python(code: str) -> bool:
    """Whether a block without a language holds Python: it parses, with an import, a definition, an assignment or
    a call (a folder tree, a shell command or a bare path does not)."""
    try:
        tree = ast.parse(code)
    except (SyntaxError, ValueError):
        return False
    statements = (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.ClassDef, ast.Assign, ast.AnnAssign, ast.With)
    return any(
        isinstance(node, statements) or (isinstance(node, ast.Expr) and isinstance(node.value, ast.Call))
        for node in tree.body
    )


def python_language(block: Block) -> str | None:
    """How ``block`` shows Python (``"fence"``, ``"directive"``, ``"rst"``, ``"literalinclude"``, ``"bare"``), or
    ``None`` where it does not."""
    directive = re.match(r"\{(?P<name>[\w:-]+)\}\s*(?P<argument>.*)", block.info)
    if directive is not None:
        name, argument = directive["name"], directive["argument"].split()
        if name in _CODE_DIRECTIVES and argument and argument[0].lower() in PYTHON_LANGUAGES:
            return "directive"
        if name == "literalinclude" and (
            (argument and argument[0].endswith(".py")) or re.search(r"^\s*:language:\s*python", block.code, re.M)
        ):
            return "literalinclude"
        if name == "eval-rst" and _RST_PYTHON.search(block.code):
            return "rst"
        return None
    language = re.split(r"[\s{]", block.info.lstrip("."), maxsplit=1)[0].lower()
    if language in PYTHON_LANGUAGES:
        return "fence"
    if not block.info and _looks_like_python(block.code):
        return "bare"
    return None


class PythonBlock(NamedTuple):
    where: str
    #: ``"run"``, ``"not run"`` (with its reason), or why it is neither
    status: str


def classify_python_blocks(text: str, name: str, runs: bool) -> list[PythonBlock]:
    """The Python blocks of the Markdown ``text`` (named ``name`` in messages), each run (a ```` ```python ```` fence
    at the start of a line, on a page whose examples run: ``runs``), not run with a reason (a ``{code-block} python``
    directive after a ``<!-- not run: reason -->`` line), or neither (its status says why)."""
    lines = text.split("\n")
    classified = []
    for block in fenced_blocks(text):
        how = python_language(block)
        if how is None:
            continue
        where = f"{name}:{block.line}"
        before = [line.strip() for line in lines[: block.line - 1] if line.strip()]
        if how == "fence" and block.fence == "```" and block.info == "python" and not block.indent:
            status = "run" if runs else "never run: it is in a file that a page includes, whose examples are not run"
        elif (
            how == "directive"
            and block.info.startswith("{code-block}")
            and before
            and _NOT_RUN_REASON.match(before[-1])
        ):
            status = "not run"
        elif how == "directive":
            status = (
                "a Python directive without a '<!-- not run: reason -->' line right before it (or not {code-block})"
            )
        elif how == "fence":
            status = (
                "never run: only a fence of exactly ```python at the start of a line runs, not "
                f"{block.indent + block.fence + block.info!r}"
            )
        elif how == "bare":
            status = "never run: a fence without a language that holds Python (write it as ```python)"
        else:
            status = f"never run: Python shown by {'an {eval-rst} block' if how == 'rst' else '{literalinclude}'}"
        classified.append(PythonBlock(where, status))
    return classified


def included_files() -> dict[Path, Path]:
    """The Markdown files the pages include (``{include}``), each with a page that includes it."""
    found = {}
    for page in pages():
        for match in _INCLUDE_PATH.finditer(page_text(page)):
            path = (page.parent / match["path"]).resolve()
            if path.suffix == ".md" and path.is_file() and path not in pages():
                found.setdefault(path, page)
    return found


def all_python_blocks() -> list[PythonBlock]:
    """The Python blocks of every page and of every file a page includes."""
    blocks = []
    for page in pages():
        blocks += classify_python_blocks(page_text(page), shown(page), runs=True)
    for path, page in included_files().items():
        blocks += classify_python_blocks(page_text(path), f"{shown(path)} (included by {shown(page)})", runs=False)
    return blocks


def test_every_python_block_runs_or_says_why_not():
    blocks = all_python_blocks()
    neither = [f"{block.where}: {block.status}" for block in blocks if block.status not in ("run", "not run")]
    assert neither == [], (
        "Every Python block of the docs runs (a ```python fence at the start of a line) or is marked not run "
        "('<!-- not run: reason -->', then a {code-block} python directive):\n" + "\n".join(neither)
    )
    # The blocks this check calls run are exactly those test_examples_run runs
    assert sorted(block.where for block in blocks if block.status == "run") == sorted(
        example.name for example in examples()
    )
    assert len([block for block in blocks if block.status == "not run"]) <= MAX_NOT_RUN
    assert included_files(), "the results pages include their reports: the included files were not found"


#: One block of each form: (Markdown, the status expected; "neither" for a block that is neither run nor marked)
_BLOCK_FORMS = [
    ("```python\nx = 1\n```", "run"),
    ("<!-- not run: needs a trained model -->\n```{code-block} python\nx = 1\n```", "not run"),
    ("<!-- not run: needs a trained model -->\n:::{code-block} python\nx = 1\n:::", "not run"),
    ("```{code-block} python\nx = 1\n```", "neither"),
    ("<!-- not run: reason -->\n```{code} python\nx = 1\n```", "neither"),
    ("````python\nx = 1\n````", "neither"),
    ("~~~python\nx = 1\n~~~", "neither"),
    ("```python title=example.py\nx = 1\n```", "neither"),
    ("```Python\nx = 1\n```", "neither"),
    ("```py\nx = 1\n```", "neither"),
    ("```pycon\n>>> x = 1\n```", "neither"),
    ("- an item:\n\n  ```python\n  x = 1\n  ```", "neither"),
    ("````{note}\n```python\nx = 1\n```\n````", "run"),
    ("````{note}\n  ```python\n  x = 1\n  ```\n````", "neither"),
    ("```\nimport a2d_envs\n```", "neither"),
    ("```{eval-rst}\n.. code-block:: python\n\n   x = 1\n```", "neither"),
    ("```{literalinclude} ../benchmarks/fairness.py\n```", "neither"),
    ("```bash\npython -m sb3_a2d.train --algo a2d\n```", None),
    ("```\nsb3_a2d/   the algorithms (a2d/, a2d_trpo/)\nenvs/      the a2d_envs package\n```", None),
    ("```\nlogs/a2d/TigerDoor_1\n```", None),
    ("```{eval-rst}\n.. autoclass:: sb3_a2d.A2D\n```", None),
]


@pytest.mark.parametrize("markdown, expected", _BLOCK_FORMS, ids=[str(i) for i in range(len(_BLOCK_FORMS))])
def test_python_block_check_sees_every_form(markdown, expected):
    """The check of :func:`test_every_python_block_runs_or_says_why_not` fails on each way of writing Python that
    escapes the examples' test, and passes the two that do not."""
    text = f"# A page\n\nSome prose.\n\n{markdown}\n\nMore prose.\n"
    blocks = classify_python_blocks(text, "page.md", runs=True)
    if expected is None:
        assert blocks == []
        return
    (block,) = blocks
    if expected == "neither":
        assert block.status not in ("run", "not run"), block
    else:
        assert block.status == expected, block
    # The examples' own pattern runs exactly the blocks called run here
    assert bool(_EXAMPLE.search(text)) == (expected == "run")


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
    ids = [
        *a2d_envs.GRIDWORLD_IDS,
        *a2d_envs.DRIVING_IDS,
        *getattr(a2d_envs, "MEMORY_IDS", {}),
        *a2d_envs.EXTERNAL_IDS,
        *a2d_envs.CONTROL_IDS,
        *a2d_envs.POPGYM_IDS,
    ]
    assert [env_id for env_id in ids if f"`{env_id}`" not in text] == []


#: A command line of the package's tools, with its continuation lines
_COMMAND = re.compile(r"python -m (?:sb3_a2d\.(?P<tool>[a-z_.]+)|a2d_experiments)(?P<args>(?:[^\n\\]|\\\n)*)")


def commands(tool_pattern: str) -> list[tuple[str, list[str]]]:
    """``(where, arguments)`` of every ``python -m sb3_a2d.<tool> ...`` command of the docs whose tool matches (the
    experiment runner, ``python -m a2d_experiments``, is the tool ``experiments``)."""
    found = []
    for page in pages():
        text = page_text(page)
        for match in _COMMAND.finditer(text):
            if re.fullmatch(tool_pattern, match.group("tool") or "experiments"):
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
    from a2d_experiments import FAMILIES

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


# ----- the "Can I use?" tables -----

#: The algorithm each page with a "Can I use?" table is about, and its policy
CAN_I_USE = {
    "modules/a2d.md": ("A2D", "MultiInputPolicy"),
    "modules/a2d_trpo.md": ("A2DTRPO", "MultiInputPolicy"),
    "modules/recurrent_a2d.md": ("RecurrentA2D", "MultiInputLstmPolicy"),
    "modules/asym_ppo.md": ("AsymmetricPPO", "MultiInputPolicy"),
    "modules/gpo.md": ("GPO", "MultiInputPolicy"),
    "modules/recurrent_gpo.md": ("RecurrentGPO", "MultiInputLstmPolicy"),
}
_CAN_I_USE_ROW = re.compile(r"^\| *(?P<space>\w+) *\| *(?P<action>✔️|❌)[^|]*\| *(?P<observation>✔️|❌)[^|]*\|", re.M)


def can_i_use_table(page: Path) -> dict[str, tuple[bool, bool]]:
    """The spaces of a page's "Can I use?" table: ``{space: (as action, as observation)}``."""
    text = page_text(page)
    section = text[text.index("## Can I use?") :]
    section = section[: section.find("\n## ", 1)] if "\n## " in section[1:] else section
    return {row["space"]: (row["action"] == "✔️", row["observation"] == "✔️") for row in _CAN_I_USE_ROW.finditer(section)}


def _space(name: str, for_action: bool):
    from gymnasium import spaces

    return {
        "Discrete": spaces.Discrete(3),
        "Box": spaces.Box(-1.0, 1.0, (2,), dtype=np.float32),
        "MultiDiscrete": spaces.MultiDiscrete([2, 3]),
        "MultiBinary": spaces.MultiBinary(2),
        "Dict": spaces.Dict(
            {
                "state": spaces.Box(-1.0, 1.0, (3,), dtype=np.float32),
                "obs": spaces.Box(-1.0, 1.0, (2,), dtype=np.float32),
            }
        )
        if not for_action
        else spaces.Dict({"a": spaces.Discrete(2)}),
    }[name]


def takes(algorithm: str, policy: str, observation_space, action_space) -> str:
    """What the algorithm does with these spaces: ``"refused"`` (the constructor says it does not take them),
    ``"learns"`` (it is built and learns a rollout), or, where it is built and then fails, the error."""
    import gymnasium as gym

    import sb3_a2d

    class Env(gym.Env):
        def __init__(self) -> None:
            self.observation_space, self.action_space = observation_space, action_space

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.observation_space.seed(seed)
            self.steps = 0
            return self.observation_space.sample(), {}

        def step(self, action):
            self.steps += 1
            return self.observation_space.sample(), 0.0, False, self.steps >= 8, {}

    keys = (
        dict(critic_keys=("state",), actor_keys=("obs",))
        if algorithm == "AsymmetricPPO"
        else dict(expert_keys=("state",), trainee_keys=("obs",))
        if algorithm in ("GPO", "RecurrentGPO")  # no imitation buffer: the learner imitates on the rollout
        else dict(expert_keys=("state",), trainee_keys=("obs",), imitation_buffer_size=16)
    )
    budget = dict(n_steps=16, batch_size=16) if algorithm == "A2DTRPO" else dict(n_steps=16, batch_size=16, n_epochs=1)
    try:
        model = getattr(sb3_a2d, algorithm)(policy, Env(), seed=0, **keys, **budget)
    except (ValueError, AssertionError, TypeError, NotImplementedError):
        return "refused"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model.learn(16)
    except Exception as error:  # built, then failed: a bug, neither a "✔️" nor a "❌"
        return f"built, then failed in learn: {type(error).__name__}: {error}"
    return "learns"


#: Rows of the tables that the code does not live up to yet, each with why; the test fails once one is fixed, so that
#: the entry goes
#: Rows of the tables that the code does not hold to yet: (page, row) -> why (none now)
KNOWN_WRONG: dict[tuple[str, str], str] = {}


@pytest.mark.parametrize("page", sorted(CAN_I_USE))
def test_can_i_use_tables_say_what_the_algorithms_take(page):
    """Each row of an algorithm page's "Can I use?" table is what the algorithm does: ✔️ where it learns with an
    action space of that kind (a Dict observation) or an observation space of that kind (a Discrete action), ❌
    where its constructor refuses it (every algorithm reads keys of a Dict observation)."""
    import sb3_a2d

    path = DOCS / page
    algorithm, policy = CAN_I_USE[page]
    if not hasattr(sb3_a2d, algorithm) or not path.is_file():
        pytest.skip(f"sb3_a2d.{algorithm} is not in this version of the package")
    table = can_i_use_table(path)
    assert set(table) == {"Discrete", "Box", "MultiDiscrete", "MultiBinary", "Dict"}, table
    dict_observation, discrete_action = _space("Dict", False), _space("Discrete", True)
    wrong = {}
    for space, (as_action, as_observation) in table.items():
        for role, claimed, outcome in (
            ("action", as_action, takes(algorithm, policy, dict_observation, _space(space, True))),
            ("observation", as_observation, takes(algorithm, policy, _space(space, False), discrete_action)),
        ):
            if outcome != ("learns" if claimed else "refused"):
                wrong[f"{space} as {role}"] = f"the table says {'✔️' if claimed else '❌'}; {outcome}"
    known = {row for (known_page, row) in KNOWN_WRONG if known_page == page}
    assert {row: why for row, why in wrong.items() if row not in known} == {}, page
    assert known <= set(wrong), f"{page}: {sorted(known - set(wrong))} work now: take them out of KNOWN_WRONG"


def test_every_can_i_use_table_is_checked():
    with_table = {shown(page) for page in pages() if "## Can I use?" in page_text(page)}
    assert with_table and with_table <= set(CAN_I_USE), with_table


def test_no_page_or_script_names_the_runner_by_its_former_module():
    """The runner is ``a2d_experiments``: ``sb3_a2d.experiments`` (which only raises an ImportError naming it) appears
    in no page, script, entry or module, but the released sections of the CHANGELOG, which describe their release."""
    root = Path(__file__).resolve().parent.parent
    paths = [root / "README.md", *(root / "docs").rglob("*.md"), *(root / "benchmarks").glob("*.py")]
    paths += [*(root / "a2d_experiments").rglob("*.py"), *(root / "zoo_configs").glob("*.yml")]
    paths += [path for path in (root / "sb3_a2d").rglob("*.py") if "experiments" not in path.parts]
    assert [str(path.relative_to(root)) for path in paths if "sb3_a2d.experiments" in path.read_text()] == []
    unreleased = (root / "CHANGELOG.md").read_text().split("\n## [0.2.0]")[0].split("\n- ")
    mentions = [entry.split("\n")[0] for entry in unreleased if "sb3_a2d.experiments" in entry]
    assert mentions == [
        "The experiment runner and reports are a package of their own beside the library, `a2d_experiments`"
    ]
