"""Budgets: how many arms a policy may act on in a step."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["check_budget", "resolve_budget"]


def check_budget(budget: Any, n_arms: int) -> int:
    """The budget as an int: an integer in [0, n_arms], or a clear error.

    Examples
    --------
    >>> from policy.core.budget import check_budget
    >>> check_budget(3, 10)
    3
    """
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)):
        raise ValueError(f"budget must be an integer number of arms; got {budget!r}")
    if budget < 0:
        raise ValueError(f"budget must be >= 0; got {budget}")
    if budget > n_arms:
        raise ValueError(f"budget ({budget}) is larger than the population ({n_arms} arms)")
    return int(budget)


def resolve_budget(budget: Any, n_arms: int) -> int:
    """A number of calls from an integer ``K`` or a fraction of the arms in (0, 1).

    A fraction is rounded to the nearest whole call (the paper's 2 % of 2,290 is 46).

    Parameters
    ----------
    budget : int, float or str
        ``K >= 1`` calls, or a fraction strictly between 0 and 1.
    n_arms : int
        Arms in the population.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        If the budget is not a number, is 0 or negative, is a fraction that rounds to no
        call, or is larger than the population.

    Examples
    --------
    >>> from policy import resolve_budget
    >>> resolve_budget("0.02", 2290), resolve_budget(9, 90)
    (46, 9)
    """
    text = str(budget).strip()
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"budget must be a number of calls or a fraction in (0, 1); got "
                         f"{budget!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"budget must be at least 1 call or a fraction in (0, 1); got "
                         f"{budget!r}")
    if value < 1:
        k = math.floor(value * n_arms + 0.5)
        if k == 0:
            raise ValueError(f"budget {budget!r} of {n_arms} arms rounds to 0 calls; give a "
                             "number of calls (for instance 1) or a larger fraction")
        return k
    if value != int(value):
        raise ValueError(f"budget must be a whole number of calls or a fraction in (0, 1); "
                         f"got {budget!r}")
    return check_budget(int(value), n_arms)
