"""The ``run`` command's progress bar: runs done out of the command's runs, and interactions done out of theirs.

    runs 1/4 done:  40%|████      | 3276/8192 interactions [00:12<00:18, done TigerDoor/rl_mdp/seed 0]

A run's interactions come from three sources, whichever is furthest: the reports its training sends after each
rollout (:func:`a2d_experiments.backends.report_progress`; they reach the command from this process and from
local workers), the ``own_interactions`` of its attempt's ``progress.csv`` (read for submitit's jobs, whose
reports cannot reach the command: the bar then moves at each evaluation), and its end (its whole budget, however
it ended: trained here, or finished by another command). A run never counts for more than its budget.
"""

from typing import Any

#: What the bar shows: runs done / runs, then the interactions
BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} interactions [{elapsed}<{remaining}{postfix}]"


class RunsProgress:
    """The bar of a command's runs.

    :param budgets: Run folder (as reports name it) -> the interactions the run trains for
    :param bar_options: More keyword arguments of ``tqdm`` (a ``file`` to write to, say)
    """

    def __init__(self, budgets: dict[str, int], **bar_options: Any) -> None:
        from tqdm.auto import tqdm

        self.budgets = dict(budgets)
        self.runs_done = 0
        #: Interactions counted per run, and what its reports add up to
        self.counted = dict.fromkeys(self.budgets, 0)
        self._reported = dict.fromkeys(self.budgets, 0)
        total = sum(self.budgets.values()) or None
        options = {"unit": "step", "dynamic_ncols": True, "bar_format": BAR_FORMAT, **bar_options}
        self.bar = tqdm(total=total, desc=self._description(), **options)

    @property
    def runs_total(self) -> int:
        return len(self.budgets)

    @property
    def interactions(self) -> int:
        """The interactions counted so far, over all runs."""
        return sum(self.counted.values())

    def _description(self) -> str:
        return f"runs {self.runs_done}/{self.runs_total} done"

    def _count(self, folder: str, interactions: int) -> None:
        """Count ``interactions`` for the run of ``folder`` where they are more than counted so far."""
        if folder not in self.budgets:
            return
        interactions = min(int(interactions), self.budgets[folder])
        if interactions > self.counted[folder]:
            self.bar.update(interactions - self.counted[folder])
            self.counted[folder] = interactions
            self.changed()

    def reported(self, folder: str, interactions: int) -> None:
        """A run's report: ``interactions`` more of its interactions are done."""
        if folder in self._reported:
            self._reported[folder] += interactions
            self._count(folder, self._reported[folder])

    def evaluated_at(self, folder: str, interactions: int | None) -> None:
        """The run's attempt has evaluated after ``interactions`` of its interactions (``None``: not yet)."""
        if interactions is not None:
            self._count(folder, interactions)

    def run_done(self, folder: str, label: str | None = None) -> None:
        """The run of ``folder`` has ended (trained, or found finished): its whole budget counts.

        :param label: What the bar says was done last
        """
        self.runs_done += 1
        self.bar.set_description_str(self._description(), refresh=False)
        if label is not None:
            self.bar.set_postfix_str(label, refresh=False)
        self._count(folder, self.budgets.get(folder, 0))
        self.bar.refresh()
        self.changed()

    def changed(self) -> None:
        """Called after every change of the counts (a hook for tests)."""

    def close(self) -> None:
        self.bar.close()
