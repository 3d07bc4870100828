import os

from setuptools import find_packages, setup

with open(os.path.join("sb3_a2d", "version.txt")) as file_handler:
    __version__ = file_handler.read().strip()

with open("README.md", encoding="utf-8") as file_handler:
    long_description = file_handler.read()

# rl_zoo3.enjoy imports requests without declaring it; python -m sb3_a2d.train logs to TensorBoard by default
extras_zoo = ["rl-zoo3>=2.9", "optuna>=3.0", "requests", "tensorboard"]
extras_driving = ["highway-env>=1.10"]
extras_external = ["minigrid>=3.0"]
# Gymnasium's MuJoCo v5 tasks (a2d_envs.control) need MuJoCo itself; POPGym's tasks (a2d_envs.popgym_tasks) were
# checked with popgym 1.0.7, whose only dependencies are NumPy and Gymnasium
extras_mujoco = ["mujoco>=3"]
extras_popgym = ["popgym>=1.0.7,<1.1"]
# The report's figures (matplotlib, pandas); rl_zoo3.plots (seaborn, scipy; rl-zoo3 itself comes with the zoo extra)
# and the aggregate figure (rliable, imported lazily). pandas < 3 as rl-zoo3's own plots extra has it: rliable pins
# arch < 8, and arch 7 does not import with pandas 3
extras_plots = ["matplotlib", "pandas>=2.2,<3", "seaborn", "scipy>=1.10", "rliable>=1.2"]
# python -m a2d_experiments: builds methods from the zoo entries, locks run folders with filelock; --backend
# submitit hands runs to SLURM (or local subprocesses)
extras_experiments = [*extras_zoo, "filelock>=3.12", "tqdm", "submitit>=1.5"]
# ruff (lint and format) and mypy run in .ci/run before the tests; ruff's minor version fixes its formatting
# The Sphinx site (docs/requirements.txt, which pins the same ranges); its API pages import the zoo and driving parts
extras_docs = ["sphinx>=9.0,<10", "myst-parser>=5.0,<6", "sphinx-rtd-theme>=3.1,<4"]
extras_tests = ["pytest", "pytest-xdist", "tqdm", "rich", "tensorboard", "ruff>=0.17,<0.18", "mypy>=2.4"]

# The commands of the zoo extra under their own names (rl-zoo3's own are rl_zoo3 train, enjoy, ...), as
# python -m sb3_a2d.train etc. run them, and the experiment runner's (python -m a2d_experiments)
console_scripts = [
    "sb3-a2d-train = sb3_a2d.zoo.cli:train",
    "sb3-a2d-enjoy = sb3_a2d.zoo.cli:enjoy",
    "sb3-a2d-record-video = sb3_a2d.zoo.cli:record_video",
    "sb3-a2d-push-to-hub = sb3_a2d.zoo.cli:push_to_hub",
    "sb3-a2d-load-from-hub = sb3_a2d.zoo.cli:load_from_hub",
    "sb3-a2d-experiments = a2d_experiments.cli:console_main",
]

setup(
    name="sb3-a2d",
    version=__version__,
    description="A2D (adaptive asymmetric DAgger) for Stable-Baselines3",
    long_description=long_description,
    long_description_content_type="text/markdown",
    # An SPDX expression (PEP 639; pyproject.toml's build-system asks for the setuptools that writes it)
    license_expression="MIT",
    # The paper's; the package has no public repository or documentation host yet to list as Source/Documentation
    project_urls={"Paper": "https://arxiv.org/abs/2012.15566"},
    # The library (sb3_a2d), its environments (a2d_envs) and, apart from both, the research code that makes the
    # results (a2d_experiments: the runner and reports, which `import sb3_a2d` never loads; its dependencies are
    # the experiments and plots extras)
    packages=[*find_packages(include=["sb3_a2d", "sb3_a2d.*"]), "a2d_envs", "a2d_experiments"],
    package_dir={"sb3_a2d": "sb3_a2d", "a2d_envs": "envs", "a2d_experiments": "a2d_experiments"},
    # sb3_a2d/zoo_configs is a symlink to the repository's zoo_configs/ (as rl-zoo3 ships hyperparams/): the wheel
    # gets the YAML files themselves
    package_data={"sb3_a2d": ["version.txt", "py.typed", "zoo_configs/*.yml"]},
    # PEP 604 annotations in signatures, and stable-baselines3 2.9 itself
    python_requires=">=3.10",
    install_requires=[
        "stable-baselines3>=2.9",
        "sb3-contrib>=2.9",
        "gymnasium>=1.0",
        "torch>=2.3",
        "numpy",
    ],
    entry_points={"console_scripts": console_scripts},
    extras_require={
        "zoo": extras_zoo,
        "driving": extras_driving,
        "external": extras_external,
        "mujoco": extras_mujoco,
        "popgym": extras_popgym,
        "plots": extras_plots,
        "experiments": extras_experiments,
        "docs": extras_docs,
        "tests": extras_tests,
        "all": extras_zoo
        + extras_driving
        + extras_external
        + extras_mujoco
        + extras_popgym
        + extras_plots
        + extras_experiments
        + extras_docs
        + extras_tests,
    },
    classifiers=[
        "Programming Language :: Python :: 3",
        "Programming Language :: Python :: 3 :: Only",
        "Topic :: Scientific/Engineering :: Artificial Intelligence",
        "Typing :: Typed",
    ],
)
