"""The experiment runner's former place: it is the package ``a2d_experiments`` beside the library.

``python -m sb3_a2d.experiments ...`` and ``import sb3_a2d.experiments`` end here with an error that names the
new command and module, rather than with a bare ``ModuleNotFoundError``.
"""

raise ImportError(
    "The experiment runner moved out of the library: run `python -m a2d_experiments ...` (or "
    "`sb3-a2d-experiments ...`) and import `a2d_experiments` instead of `sb3_a2d.experiments` "
    '(pip install "sb3-a2d[experiments]")'
)
