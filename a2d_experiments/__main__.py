"""``python -m a2d_experiments run|report ...``: see :mod:`a2d_experiments.cli`."""

from a2d_experiments.cli import main

if __name__ == "__main__":
    main()
