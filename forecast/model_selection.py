"""Tuning forecasters: arm-held-out folds, a rollout scorer, and the choice of kind and history.

A :class:`markovtest.Panel` is indexed by arm (``panel[rows]``, ``len(panel)``), so
scikit-learn's model selection takes a panel as ``X`` and its samples are the arms: any
split holds whole arms out, and no arm's windows are ever on both sides. The forecasters
need no ``predict``/``score`` in scikit-learn's sense (a "prediction" of an arm is a
trajectory, not a number); :class:`RolloutScorer` says what is scored: multi-step
rollouts from each held-out arm's own past under its recorded actions, as TARI forecasts.
"""

from __future__ import annotations

import textwrap
import time
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import pandas as pd
from sklearn.utils.validation import check_is_fitted

from markovtest import Panel
from markovtest.heldout import folds_by_arm, one_se_rule
from markovtest.seeds import RandomState, as_seed

from .forecasters import NextStateForecaster
from .registry import FORECASTERS, make_forecaster
from .rollout import StartWindows, check_horizon, rollout
from .windows import WindowLayout, feature_matrix, require_actions, sliding_windows

__all__ = ["ArmKFold", "ForecasterSelection", "RolloutScorer", "rollout_errors",
           "select_forecaster"]

# origins rolled out in one batch: bounds the memory of a large panel's rollouts
_BLOCK = 20_000


def _check_int(value: Any, name: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    return int(value)


class ArmKFold:
    """K folds of whole arms, drawn at random: a scikit-learn cross-validation splitter.

    Each arm (a sample of a :class:`markovtest.Panel`) is in exactly one test fold, and
    all its windows go with it; with ``groups`` the arms of one group (a site, a
    household) stay together. The folds are those of :func:`markovtest.heldout_loglik`
    on the same panel with the same seed (without groups), so an order test and a
    forecaster's tuning hold out the same arms.

    Parameters
    ----------
    n_splits : int, default=5
        Number of folds (at least 2).
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the assignment of arms (or groups) to folds.

    Raises
    ------
    ValueError
        If ``n_splits`` is not an integer >= 2.

    See Also
    --------
    RolloutScorer : What a held-out fold is scored on.

    Examples
    --------
    >>> import numpy as np
    >>> from forecast import ArmKFold
    >>> from markovtest import as_panel
    >>> panel = as_panel(np.full((6, 4), 0.5), actions=np.zeros((6, 4)))
    >>> [test.tolist() for _, test in ArmKFold(3).split(panel)]
    [[2, 3], [4, 5], [0, 1]]
    >>> [test.tolist() for _, test in ArmKFold(2).split(panel, groups=[0, 0, 1, 1, 2, 2])]
    [[0, 1, 4, 5], [2, 3]]
    """

    def __init__(self, n_splits: int = 5, random_state: RandomState = 0) -> None:
        self.n_splits = _check_int(n_splits, "n_splits", 2)
        self.random_state = random_state

    def __repr__(self) -> str:
        return f"ArmKFold(n_splits={self.n_splits}, random_state={self.random_state!r})"

    def get_n_splits(self, X: Any = None, y: Any = None, groups: Any = None) -> int:
        """Number of folds.

        Examples
        --------
        >>> from forecast import ArmKFold
        >>> ArmKFold(4).get_n_splits()
        4
        """
        return self.n_splits

    def split(self, X: Any, y: Any = None,
              groups: Any = None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Positions of the training and test arms of each fold.

        Parameters
        ----------
        X : markovtest.Panel or array-like of shape (n_arms, ...)
            The arms.
        y : None
            Ignored (scikit-learn's signature).
        groups : array-like of shape (n_arms,), optional
            Arms with the same label are held out together.

        Yields
        ------
        train, test : numpy.ndarray of int
            Sorted positions of the arms.

        Raises
        ------
        ValueError
            If there are fewer arms (or groups) than folds, or ``groups`` has the wrong
            length.

        Examples
        --------
        See :class:`ArmKFold`.
        """
        n = len(X)
        labels = np.arange(n) if groups is None else np.asarray(groups)
        if labels.shape != (n,):
            raise ValueError(f"groups must have one label per arm ({n}); got shape "
                             f"{labels.shape}")
        units, unit_of = np.unique(labels, return_inverse=True)
        if len(units) < self.n_splits:
            what = "arms" if groups is None else "groups"
            raise ValueError(f"n_splits={self.n_splits} folds need at least {self.n_splits} "
                             f"{what}; X has {len(units)}")
        for fold in folds_by_arm(len(units), self.n_splits, self.random_state):
            test = np.isin(unit_of, fold)
            yield np.flatnonzero(~test), np.flatnonzero(test)


def _origins(forecaster: NextStateForecaster, panel: Panel,
             origin_history: int | None) -> tuple[np.ndarray, np.ndarray]:
    """Arm rows and steps t of the rollouts' origins (complete windows whose s[t+1] is seen)."""
    h = forecaster.layout_.history
    if origin_history is None:
        layout = WindowLayout(h, forecaster.layout_.action_history)
    else:
        if _check_int(origin_history, "origin_history", 1) < h:
            raise ValueError(f"origin_history must be at least the forecaster's history {h}; "
                             f"got {origin_history}")
        layout = WindowLayout(int(origin_history), True)
    w = sliding_windows(panel, layout)
    return w.arm, w.t


def rollout_errors(forecaster: NextStateForecaster, panel: Panel, horizon: int = 52,
                   origin_history: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each arm's summed absolute error of its rollouts, and how many forecasts they hold.

    From every origin t (a complete window ending at t whose ``s[t+1]`` is observed) the
    forecaster rolls ``horizon`` steps ahead under the arm's recorded actions; the forecast
    of ``s[t+j+1]`` is scored where that state is observed. A rollout stops at the arm's
    last step or before its first missing action (what would have been done is unknown).

    Parameters
    ----------
    forecaster : NextStateForecaster
        Fitted.
    panel : markovtest.Panel
        Held-out arms.
    horizon : int, default=52
    origin_history : int, optional
        Origins need this many observed states (and their actions); default the
        forecaster's own history.

    Returns
    -------
    sums, counts : numpy.ndarray of shape (n_arms,)

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from forecast.model_selection import rollout_errors
    >>> from markovtest import as_panel
    >>> panel = as_panel([[0.9, 0.8, 0.7, 0.6, 0.5]] * 3, actions=[[0] * 5] * 3)
    >>> f = ARXForecaster(history=1, interactions=False).fit(panel)
    >>> sums, counts = rollout_errors(f, panel, horizon=2)
    >>> counts.tolist()       # origins t = 0..3, two steps from each but the last
    [7.0, 7.0, 7.0]
    """
    check_is_fitted(forecaster, "layout_")
    horizon = check_horizon(horizon)
    arm, t = _origins(forecaster, panel, origin_history)
    layout = forecaster.layout_
    s, acts, T = panel.states, require_actions(panel), panel.n_steps
    feats = feature_matrix(panel, layout)
    sums, counts = np.zeros(panel.n_arms), np.zeros(panel.n_arms)
    horizon = min(horizon, T - 1)       # no state after the panel's last step to score
    for lo in range(0, len(arm), _BLOCK):
        a, t0 = arm[lo: lo + _BLOCK], t[lo: lo + _BLOCK]
        lags = t0[:, None] - np.arange(layout.history)[None, :]
        past = acts[a[:, None], lags[:, 1:]].astype(float)
        steps = t0[:, None] + np.arange(horizon)[None, :]          # the steps acted at
        plan = acts[a[:, None], np.minimum(steps, T - 1)]
        go = np.cumprod((steps < T - 1) & (plan >= 0), axis=1).astype(bool)
        start = StartWindows(s[a[:, None], lags], np.where(past < 0, 0.0, past),
                             None if feats is None else feats[a], t0, panel.arms[a])
        paths = rollout(forecaster, start, np.where(go, plan, 0).astype(float), horizon).paths
        truth = s[a[:, None], np.minimum(steps + 1, T - 1)]
        scored = go & ~np.isnan(truth)
        err = np.where(scored, np.abs(paths - np.where(scored, truth, 0.0)), 0.0)
        sums += np.bincount(a, weights=err.sum(axis=1), minlength=panel.n_arms)
        counts += np.bincount(a, weights=scored.sum(axis=1), minlength=panel.n_arms)
    return sums, counts


class RolloutScorer:
    """A scikit-learn scorer of multi-step rollouts: minus their mean absolute error.

    ``scorer(forecaster, panel)`` rolls the fitted forecaster ``horizon`` steps ahead from
    every complete window of every arm of ``panel`` under the arm's recorded actions and
    returns minus the mean absolute error of all scored forecasts (scikit-learn maximises
    a score). ``horizon=1`` is the one-step error (:func:`walk_forward`'s MAE@1); the
    default is TARI's own horizon.

    Parameters
    ----------
    horizon : int, default=52
        Steps of each rollout.
    origin_history : int, optional
        Start rollouts only where this many states (and their actions) are observed.
        Forecasters of different histories are scored on the same forecasts when it is
        the largest history of a grid; by default each is scored from its own windows
        (a longer history then has fewer, later origins).

    Raises
    ------
    ValueError
        If ``horizon`` or ``origin_history`` is not a positive integer (when called, as
        scikit-learn's own scorers do).

    See Also
    --------
    ArmKFold : The folds to score on.
    select_forecaster : Kind and history chosen by this score over arm-held-out folds.

    Examples
    --------
    >>> from sklearn.model_selection import GridSearchCV
    >>> from forecast import ARXForecaster, ArmKFold, RolloutScorer
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> panel = simulate_agents(make_agents(40, random_state=0), n_steps=30, random_state=0)
    >>> search = GridSearchCV(ARXForecaster(), {"history": [1, 3]}, cv=ArmKFold(4),
    ...                       scoring=RolloutScorer(horizon=5, origin_history=3)).fit(panel)
    >>> search.best_params_
    {'history': 3}
    """

    def __init__(self, horizon: int = 52, origin_history: int | None = None) -> None:
        self.horizon = horizon
        self.origin_history = origin_history

    def __repr__(self) -> str:
        return f"RolloutScorer(horizon={self.horizon!r}, origin_history={self.origin_history!r})"

    def __call__(self, estimator: NextStateForecaster, X: Panel, y: Any = None) -> float:
        """Minus the mean absolute error of the rollouts on the arms of ``X``.

        Raises
        ------
        TypeError
            If ``X`` is not a panel.
        ValueError
            If ``y`` is given, or no forecast can be scored.
        """
        if not isinstance(X, Panel):
            raise TypeError(f"X must be a markovtest.Panel of held-out arms; got "
                            f"{type(X).__name__}")
        if y is not None:
            raise ValueError("y must be None: the rollouts are scored on the panel's states")
        sums, counts = rollout_errors(estimator, X, self.horizon, self.origin_history)
        if counts.sum() == 0:
            raise ValueError("no rollout forecast could be scored on these arms")
        return -float(sums.sum() / counts.sum())


class ForecasterSelection:
    """The held-out rollout errors of every (kind, history) and the one chosen.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per candidate, indexed by ``kind`` and ``history``: ``error`` (mean
        absolute error of all held-out rollout forecasts), ``se`` (its standard error
        with the arms as clusters), ``gap`` and ``gap_se`` (the error above the best and
        the paired standard error of that gap over arms), ``fit_s`` (mean seconds to fit
        one fold).
    best, chosen : tuple of (str, int)
        The lowest error; the smallest history (then the lowest error) whose gap is
        within one paired standard error.
    n_arms, n_forecasts : int
        Held-out arms and forecasts scored (the same for every candidate).
    horizon, cv : int

    Examples
    --------
    See :func:`select_forecaster`.
    """

    def __init__(self, table: pd.DataFrame, best: tuple[str, int], chosen: tuple[str, int],
                 n_arms: int, n_forecasts: int, horizon: int, cv: int) -> None:
        self.table = table
        self.best = best
        self.chosen = chosen
        self.n_arms = n_arms
        self.n_forecasts = n_forecasts
        self.horizon = horizon
        self.cv = cv

    def __repr__(self) -> str:
        return (f"ForecasterSelection(chosen={self.chosen}, best={self.best}, "
                f"candidates={len(self.table)})")

    def to_frame(self) -> pd.DataFrame:
        """The candidates' errors: ``table`` itself.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> import pandas as pd
        >>> from forecast import ForecasterSelection
        >>> index = pd.MultiIndex.from_tuples([("arx", 2), ("arx", 4)],
        ...                                   names=["kind", "history"])
        >>> table = pd.DataFrame({"error": [0.21, 0.20], "se": [0.01, 0.01],
        ...                       "gap": [0.01, 0.0], "gap_se": [0.02, 0.0],
        ...                       "fit_s": [0.1, 0.1]}, index=index)
        >>> ForecasterSelection(table, ("arx", 4), ("arx", 2), 30, 900, 52, 3).to_frame().shape
        (2, 5)
        """
        return self.table

    def reason(self) -> str:
        """Why ``chosen`` was chosen, in one sentence.

        Returns
        -------
        str

        Examples
        --------
        >>> import pandas as pd
        >>> from forecast import ForecasterSelection
        >>> index = pd.MultiIndex.from_tuples([("arx", 2), ("arx", 4)],
        ...                                   names=["kind", "history"])
        >>> table = pd.DataFrame({"error": [0.21, 0.20], "se": [0.01, 0.01],
        ...                       "gap": [0.01, 0.0], "gap_se": [0.02, 0.0],
        ...                       "fit_s": [0.1, 0.1]}, index=index)
        >>> print(ForecasterSelection(table, ("arx", 4), ("arx", 2), 30, 900, 52, 3).reason())
        chose arx, history 2: the smallest history within one standard error of the best
        (arx, history 4, 0.2000); its error is 0.0100 higher, the gap's standard error 0.0200
        """
        kind, h = self.chosen
        row = self.table.loc[self.chosen]
        if self.chosen == self.best:
            text = (f"chose {kind}, history {h}: the lowest error ({row['error']:.4f}), and "
                    "no smaller history within one standard error of it")
        else:
            text = (f"chose {kind}, history {h}: the smallest history within one standard "
                    f"error of the best ({self.best[0]}, history {self.best[1]}, "
                    f"{self.table.loc[self.best, 'error']:.4f}); its error is "
                    f"{row['gap']:.4f} higher, the gap's standard error {row['gap_se']:.4f}")
        tried = self.table.index.get_level_values("history")
        if h == tried.max() and tried.nunique() > 1:
            text += "; it is the longest history tried, and a longer one may do better"
        return text

    def summary(self) -> str:
        """The table and the choice, as ``tari fit --forecaster auto`` prints them.

        Examples
        --------
        >>> from forecast import select_forecaster
        >>> from policy.synthetic.agents import make_agents, simulate_agents
        >>> panel = simulate_agents(make_agents(20, random_state=0), n_steps=20,
        ...                         random_state=0)
        >>> sel = select_forecaster(panel, kinds=["arx"], histories=[1, 3], cv=4, horizon=3)
        >>> print(sel.summary())       # doctest: +ELLIPSIS
        Held-out rollout errors: 4 folds of whole arms (20 arms), up to 3 steps ahead from
        every complete window under the recorded actions, stopping at each arm's end (960
        forecasts a candidate). error: mean absolute error of the state on the 0-1 scale; se:
        its standard error over arms; gap: above the lowest; gap_se: the gap's paired
        standard error; fit_s: seconds to fit one fold
                      error      se     gap  gap_se  fit_s
        kind history
        arx  1       0.1... 0.0...
             3       0.1... 0.0...
        chose arx, history ...
        """
        table = self.table.to_string(float_format=lambda v: f"{v:.4f}")
        head = (f"Held-out rollout errors: {self.cv} folds of whole arms ({self.n_arms} "
                f"arms), up to {self.horizon} steps ahead from every complete window under the "
                f"recorded actions, stopping at each arm's end ({self.n_forecasts} forecasts "
                "a candidate). error: mean absolute error of the state on the 0-1 scale; se: "
                "its standard error over arms; gap: above the lowest; "
                "gap_se: the gap's paired standard error; fit_s: seconds to fit one fold")
        return "\n".join([textwrap.fill(head, 88), table, textwrap.fill(self.reason(), 88)])


def select_forecaster(panel: Panel, kinds: Sequence[str] | None = None,
                      histories: Sequence[int] = (2, 4, 8), cv: int = 3, horizon: int = 52,
                      features: Sequence[str] = (), random_state: RandomState = 0,
                      progress: bool = False) -> ForecasterSelection:
    """Choose a forecaster kind and history by the rollout error on arm-held-out folds.

    Every candidate is fitted on the training arms of each :class:`ArmKFold` fold and
    scored on the held-out arms by :func:`~forecast.model_selection.rollout_errors` from
    the origins where the largest history fits, so that all are scored on the same
    forecasts. The choice is the
    smallest history (then the lowest error) whose error is within one paired standard
    error (over arms) of the lowest: a shorter window lets ``tari rank`` rank an arm sooner
    and has fewer inputs to overfit. The fitted model is not returned: fit the chosen one
    on all arms.

    Parameters
    ----------
    panel : markovtest.Panel
        States in [0, 1] with actions.
    kinds : sequence of str, optional
        Keys of :data:`forecast.FORECASTERS`; default all.
    histories : sequence of int, default=(2, 4, 8)
    cv : int, default=3
        Folds of arms (the default grid then fits 27 models: half a minute of CPU on the
        bundled HeartSteps data).
    horizon : int, default=52
        Steps of each scored rollout (TARI's default horizon).
    features : sequence of str, default=()
        Static feature columns for every candidate.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the folds and of the candidates that draw random numbers (``gbm``).
    progress : bool, default=False
        Show a progress bar (tqdm) on stderr.

    Returns
    -------
    ForecasterSelection

    Raises
    ------
    ValueError
        If a kind is unknown or repeated, a history is not a positive integer or repeated,
        ``cv`` is not an integer >= 2 or exceeds the arms, or the data are unusable
        (as :func:`forecast.sliding_windows`).

    Examples
    --------
    >>> from forecast import select_forecaster
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> panel = simulate_agents(make_agents(20, random_state=0), n_steps=20, random_state=0)
    >>> select_forecaster(panel, kinds=["arx"], histories=[1, 3], cv=4, horizon=3)
    ForecasterSelection(chosen=('arx', ...), best=('arx', ...), candidates=2)
    """
    kinds = list(FORECASTERS) if kinds is None else list(kinds)
    for k in kinds:
        if k not in FORECASTERS:
            raise ValueError(f"unknown forecaster {k!r}; choose from {', '.join(FORECASTERS)}")
    hs = [_check_int(h, "each history", 1) for h in histories]
    for name, values in (("kinds", kinds), ("histories", hs)):
        if not values or len(set(values)) != len(values):
            raise ValueError(f"{name} must be non-empty without repeats; got {list(values)!r}")
    cv = _check_int(cv, "cv", 2)
    horizon = check_horizon(horizon)
    if cv > panel.n_arms:
        raise ValueError(f"cv={cv} folds need at least {cv} arms (each fold holds out whole "
                         f"arms); the data have {panel.n_arms}")
    seed = as_seed(random_state)
    folds = list(ArmKFold(cv, seed).split(panel))
    candidates = [(h, i, k) for i, k in enumerate(kinds) for h in hs]
    sums = np.zeros((panel.n_arms, len(candidates)))
    counts = np.zeros(panel.n_arms)
    fit_s = np.zeros(len(candidates))
    jobs: Any = [(f, j) for f in range(cv) for j in range(len(candidates))]
    if progress:
        from tqdm import tqdm

        jobs = tqdm(jobs, desc="folds x candidates", unit="fit")
    for f, j in jobs:
        train, test = folds[f]
        h, _, kind = candidates[j]
        model = make_forecaster(kind, h, tuple(features), seed)
        t0 = time.perf_counter()
        model.fit(panel[train])
        fit_s[j] += (time.perf_counter() - t0) / cv
        sums[test, j], counts[test] = rollout_errors(model, panel[test], horizon, max(hs))
    return _selection(candidates, sums, counts, fit_s, horizon, cv)


def _selection(candidates: list[tuple[int, int, str]], sums: np.ndarray, counts: np.ndarray,
               fit_s: np.ndarray, horizon: int, cv: int) -> ForecasterSelection:
    """The table and the one-standard-error choice from per-arm error sums."""
    scored = counts > 0
    if scored.sum() < 2:
        raise ValueError("fewer than two held-out arms have a rollout to score; the choice "
                         "needs more arms or shorter histories")
    e, n = sums[scored], counts[scored]
    total = n.sum()
    error = e.sum(axis=0) / total
    m = len(n)   # the cluster (arm) standard error of a pooled mean: statsmodels' 'cluster'
    se = np.sqrt(m / (m - 1) * ((e - n[:, None] * error) ** 2).sum(axis=0)) / total
    # the first within one SE in the order (history, error): the smallest history, then
    # its lowest error
    order = np.lexsort((error, [h for h, _, _ in candidates]))
    first, gap, gap_se = one_se_rule(-e[:, order])
    chosen = int(order[first])
    gap, gap_se = gap[np.argsort(order)], gap_se[np.argsort(order)]
    index = pd.MultiIndex.from_tuples([(k, h) for h, _, k in candidates],
                                      names=["kind", "history"])
    table = pd.DataFrame({"error": error, "se": se, "gap": gap / total, "gap_se": gap_se / total,
                          "fit_s": fit_s}, index=index)
    names = [(k, int(h)) for h, _, k in candidates]
    return ForecasterSelection(table, names[int(np.argmin(error))], names[chosen], int(m),
                               int(total), horizon, cv)
