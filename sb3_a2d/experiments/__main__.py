"""``python -m sb3_a2d.experiments run|report ...``: see :mod:`sb3_a2d.experiments.cli`."""

from sb3_a2d.experiments.cli import main

if __name__ == "__main__":
    main()
