"""Bundled real data.

HeartSteps V1 suggestion decision points: Klasnja P. et al., "Efficacy of Contextually
Tailored Suggestions for Physical Activity: A Micro-randomized Optimization Trial of
HeartSteps", Annals of Behavioral Medicine 53(6), 2019. Published by the study team
(repository klasnja/HeartStepsV1, file data_files/suggestions.csv) under the Creative
Commons Attribution 4.0 licence (CC BY 4.0); the bundled file is a column subset of that
table (see ``data/HEARTSTEPS_README.md``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pandas as pd

from ..panel import Panel

__all__ = ["heartsteps_path", "load_heartsteps"]

#: Column roles of the HeartSteps table.
HEARTSTEPS_COLUMNS = {
    "arm": "user.index", "time": "decision.index", "state": "jbsteps30", "action": "send",
}


def heartsteps_path() -> Path:
    """Path of the bundled HeartSteps CSV file.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> from markovtest.datasets import heartsteps_path
    >>> heartsteps_path().name
    'heartsteps.csv'
    """
    return Path(str(resources.files(__package__).joinpath("data", "heartsteps.csv")))


def load_heartsteps(as_frame: bool = False) -> Panel | pd.DataFrame:
    """Load the HeartSteps V1 walking-suggestion trial (37 participants, 8,274 decisions).

    One row per decision point (5 a day for about six weeks): ``user.index`` (arm),
    ``decision.index`` (time, from 0), ``send`` (a suggestion was sent; missing when the
    phone was offline), ``jbsteps30`` (steps in the 30 minutes after the decision point;
    the state, missing 12.6 %), plus ``sugg.decision.slot``, ``avail`` and
    ``jbsteps30pre``. Data by the HeartSteps study team (Klasnja et al., Annals of
    Behavioral Medicine 53(6), 2019), licensed CC BY 4.0.

    Parameters
    ----------
    as_frame : bool, default=False
        Return the raw table instead of a :class:`~markovtest.Panel`.

    Returns
    -------
    Panel or pandas.DataFrame
        The panel has the step counts as (continuous) states and ``send`` as actions.

    Examples
    --------
    >>> from markovtest.datasets import load_heartsteps
    >>> load_heartsteps()
    Panel(n_arms=37, n_steps=309, observed states=7233, actions=yes, features=none)
    >>> load_heartsteps(as_frame=True).shape
    (8274, 7)
    """
    df = pd.read_csv(heartsteps_path())
    if as_frame:
        return df
    c = HEARTSTEPS_COLUMNS
    return Panel.from_frame(df, arm=c["arm"], time=c["time"], state=c["state"],
                            action=c["action"])
