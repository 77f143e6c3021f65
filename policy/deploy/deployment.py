"""A programme's own files: column roles, state scale, and the model file that remembers them."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from forecast import (
    ForecasterSelection,
    NextStateForecaster,
    StateScale,
    load_model,
    make_forecaster,
    save_model,
    select_forecaster,
)
from markovtest import Panel
from markovtest.seeds import RandomState, as_seed
from markovtest.tables import read_table
from policy.core._typing import ForecasterKind
from policy.deploy.calls import PLAN_COLUMNS, CallList

__all__ = ["Columns", "Deployment", "fit_deployment", "load_deployment", "read_panel",
           "save_deployment", "select_deployment"]

#: Forecasters by the names the command line uses.


@dataclass(frozen=True)
class Columns:
    """Which column of a long-format file plays which role.

    Parameters
    ----------
    arm, time, state, action : str
        Column names.
    features : tuple of str, default=()
        Static per-arm feature columns.

    Examples
    --------
    >>> from policy import Columns
    >>> Columns("id", "week", "secs", "called").as_kwargs()["state"]
    'secs'
    """

    arm: str
    time: str
    state: str
    action: str
    features: tuple[str, ...] = ()

    def as_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :meth:`markovtest.Panel.from_frame`."""
        return {"arm": self.arm, "time": self.time, "state": self.state,
                "action": self.action, "features": list(self.features) or None}

    def names(self) -> list[str]:
        """All column names, roles first."""
        return [self.arm, self.time, self.state, self.action, *self.features]


def read_panel(source: Any, columns: Columns, scale: StateScale,
               missing_action: str = "keep") -> Panel:
    """Read a long-format CSV or Parquet file (or a frame) into a panel on [0, 1].

    Parameters
    ----------
    source : str, path-like or pandas.DataFrame
        A ``.csv`` or ``.parquet`` file, a directory of Parquet files, or a frame.
    columns : Columns
    scale : StateScale
        The declared range of the raw states; a state outside it is an error.
    missing_action : {"keep", "0"}, default="keep"
        ``"keep"``: a missing action stays missing (windows that need it are not used
        and an arm whose recent action is missing cannot be ranked); ``"0"``: a missing
        action where the state was recorded reads as no action (a trial whose phone was
        offline could not deliver one). Chosen by the user, never guessed.

    Returns
    -------
    markovtest.Panel

    Raises
    ------
    ValueError
        If the file cannot be read, a column is missing, an (arm, time) row repeats, an
        action is not 0/1, a state is not a number or lies outside the scale.

    Examples
    --------
    >>> import pandas as pd
    >>> from forecast import StateScale
    >>> from policy import Columns, read_panel
    >>> df = pd.DataFrame({"id": [1, 1, 2, 2], "week": [0, 1, 0, 1],
    ...                    "secs": [120, 30, 60, 0], "called": [0, 1, 0, 0]})
    >>> read_panel(df, Columns("id", "week", "secs", "called"), StateScale(0, 120)).states
    array([[1.  , 0.25],
           [0.5 , 0.  ]])
    """
    if missing_action not in ("keep", "0"):
        raise ValueError(f"missing_action must be 'keep' or '0'; got {missing_action!r}")
    df = source if hasattr(source, "columns") else read_table(source)
    panel = Panel.from_frame(df, state_type="numeric", **columns.as_kwargs())
    panel = scale.apply(panel)
    if missing_action == "0" and panel.actions is not None:
        panel.actions = np.where((panel.actions < 0) & panel.present, 0,
                                 panel.actions).astype(np.int8)
    return panel


@dataclass(frozen=True)
class Deployment:
    """What a model file remembers besides the forecaster: how to read the next file.

    Attributes
    ----------
    columns : Columns
    scale : StateScale
    threshold : float or None
        Engagement threshold in raw units, if given at fit time.
    missing_action : str
    forecaster : str
        ``arx``, ``gbm`` or ``knn``.
    info : dict
        Training facts (file, arms, windows).

    Examples
    --------
    >>> from forecast import StateScale
    >>> from policy import Columns, Deployment
    >>> d = Deployment(Columns("id", "week", "secs", "called"), StateScale(0, 120), 30.0)
    >>> d.unit_threshold()
    0.25
    """

    columns: Columns
    scale: StateScale
    threshold: float | None = None
    missing_action: str = "keep"
    forecaster: str = "arx"
    info: dict[str, Any] = field(default_factory=dict)

    def unit_threshold(self, raw: float | None = None) -> float:
        """The threshold on [0, 1]: ``raw`` if given, else the one stored at fit time.

        Raises
        ------
        ValueError
            If neither is known, or it lies outside the state scale.
        """
        value = self.threshold if raw is None else raw
        if value is None:
            raise ValueError("no engagement threshold: give --threshold (in the state's own "
                             "units) here or when fitting")
        try:
            return float(self.scale.to_unit(float(value)))
        except ValueError:
            raise ValueError(f"threshold {value!r} is outside the state scale {self.scale}") \
                from None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        cols = asdict(self.columns)
        cols["features"] = list(self.columns.features)
        return {"columns": cols, "scale": self.scale.to_dict(), "threshold": self.threshold,
                "missing_action": self.missing_action, "forecaster": self.forecaster,
                "info": dict(self.info)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Deployment:
        """Inverse of :meth:`to_dict`."""
        c = d["columns"]
        return cls(Columns(c["arm"], c["time"], c["state"], c["action"],
                           tuple(c.get("features", ()))),
                   StateScale.from_dict(d["scale"]), d.get("threshold"),
                   d.get("missing_action", "keep"), d.get("forecaster", "arx"), d.get("info", {}))

    def read(self, source: Any) -> Panel:
        """Read a file with this deployment's columns and scale.

        Raises
        ------
        ValueError
            As :func:`read_panel`; a missing column is reported as a file that does not
            match the model.
        """
        df = source if hasattr(source, "columns") else read_table(source)
        self.check_columns(df.columns)
        return read_panel(df, self.columns, self.scale, self.missing_action)

    def in_own_terms(self, calls: CallList, horizon: int) -> CallList:
        """The call list as ``tari rank`` writes it: in the file's own column names and units.

        ``calls`` becomes ``rank``, then the arm, time and state columns under this
        deployment's names (the state back on its declared scale, to 12 significant
        digits: the arm's last recorded state), then ``tari_index``,
        ``steps_if_called``, ``steps_if_not`` and ``reason`` (:meth:`CallList.reasons`);
        ranked by a plan index (``calls.plan``), the three are ``plan_index``,
        ``value_if_called`` and ``value_if_never`` (``policy.deploy.calls.PLAN_COLUMNS``).
        ``skipped`` becomes the arm column under its own name and ``reason``.

        Parameters
        ----------
        calls : CallList
            From :func:`policy.rank_arms` (or ``rank_file``) on this deployment's data.
        horizon : int
            The horizon the indices were computed with.

        Returns
        -------
        CallList

        Raises
        ------
        ValueError
            If a column of the file has the name of one of the columns tari adds.

        Examples
        --------
        >>> import numpy as np, pandas as pd
        >>> from forecast import StateScale
        >>> from policy import CallList, Columns, Deployment
        >>> d = Deployment(Columns("id", "week", "secs", "called"), StateScale(0, 120), 30.0)
        >>> calls = pd.DataFrame({"rank": [1], "arm": ["m7"], "time": [12], "state": [0.5],
        ...                       "tari_index": [3.0], "steps_if_called": [3],
        ...                       "steps_if_not": [1]})
        >>> cl = CallList(calls, pd.DataFrame({"arm": ["m8"], "reason": ["no observed state"]}),
        ...               1, 2, ranked=np.array([3.0]))
        >>> own = d.in_own_terms(cl, horizon=52)
        >>> own.calls.columns.tolist()
        ['rank', 'id', 'week', 'secs', 'tari_index', 'steps_if_called', 'steps_if_not', 'reason']
        >>> own.calls.secs.tolist(), own.skipped.columns.tolist()
        ([60.0], ['id', 'reason'])
        """
        c = self.columns
        names = {} if calls.plan is None else PLAN_COLUMNS
        ours = ("rank", *(names.get(k, k) for k in ("tari_index", "steps_if_called",
                                                      "steps_if_not")), "reason")
        clash = [name for name in (c.arm, c.time, c.state) if name in ours]
        if clash:
            raise ValueError(f"column {clash[0]!r} of the data has the name of a column tari "
                             f"rank writes ({', '.join(ours)}); rename it in the data and "
                             "fit again")
        raw = self.scale.to_raw(calls.calls["state"].to_numpy(dtype=float))
        out = calls.calls.assign(state=[float(f"{x:.12g}") for x in raw],
                                 reason=calls.reasons(horizon))
        out = out.rename(columns={"arm": c.arm, "time": c.time, "state": c.state, **names})
        skipped = calls.skipped.rename(columns={"arm": c.arm})
        return CallList(out, skipped, calls.budget, calls.n_arms, calls.ranked,
                        calls.last_times, calls.plan)

    def check_columns(self, present: Any) -> None:
        """Refuse data that lack a column the model was fitted on.

        Raises
        ------
        ValueError
            Naming the model's columns, the missing ones and those the data have.
        """
        have = [str(c) for c in present]
        missing = [c for c in self.columns.names() if c not in have]
        if missing:
            raise ValueError(
                f"the model was fitted on columns {', '.join(map(repr, self.columns.names()))}"
                f" but the data lack {', '.join(map(repr, missing))} (they have "
                f"{', '.join(map(repr, have))})")


def fit_deployment(data: Any, columns: Columns, scale: StateScale,
                   forecaster: ForecasterKind = "arx",
                   history: int = 8, threshold: float | None = None,
                   missing_action: str = "keep",
                   random_state: RandomState = 0
                   ) -> tuple[NextStateForecaster, Deployment]:
    """Train a forecaster on a programme's history file and describe how it reads files.

    Parameters
    ----------
    data : str, path-like or pandas.DataFrame
        The programme's long-format history: a file or a frame.
    columns : Columns
    scale : StateScale
    forecaster : {"arx", "gbm", "knn"}, default="arx"
        The forecaster kind (:data:`forecast.FORECASTERS`).
    history : int, default=8
        Past states in a window (the paper uses 8 weeks on real data).
    threshold : float, optional
        Engagement threshold in raw units, stored for ``tari rank``.
    missing_action : {"keep", "0"}, default="keep"
        See :func:`read_panel`.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the gradient-boosted model.

    Returns
    -------
    forecaster : NextStateForecaster
    deployment : Deployment

    Raises
    ------
    ValueError
        If the data are invalid (see :func:`read_panel`) or no arm has a complete window.

    Examples
    --------
    >>> import pandas as pd
    >>> from forecast import StateScale
    >>> from policy import Columns, fit_deployment
    >>> df = pd.DataFrame({"id": [1] * 6 + [2] * 6, "week": list(range(6)) * 2,
    ...                    "secs": [120, 90, 60, 60, 30, 0, 100, 110, 90, 80, 70, 60],
    ...                    "called": [0, 0, 1, 0, 0, 0] * 2})
    >>> f, dep = fit_deployment(df, Columns("id", "week", "secs", "called"),
    ...                         StateScale(0, 120), history=2, threshold=30)
    >>> dep.info["windows"], dep.unit_threshold()
    (8, 0.25)
    """
    dep = Deployment(columns, scale, None if threshold is None else float(threshold),
                     missing_action, forecaster)
    if threshold is not None:
        dep.unit_threshold()
    panel = read_panel(data, columns, scale, missing_action)
    return _fitted(panel, data, dep, history, random_state)


def _fitted(panel: Panel, data: Any, dep: Deployment, history: int,
            random_state: RandomState) -> tuple[NextStateForecaster, Deployment]:
    """The deployment's forecaster kind fitted on all of ``panel``, and the training facts."""
    model = make_forecaster(dep.forecaster, history, dep.columns.features, random_state)
    model.fit(panel)
    info = {"arms": int(panel.n_arms), "windows": int(model.n_train_),
            "source": os.fspath(data) if isinstance(data, (str, os.PathLike))
            else "frame"}
    return model, replace(dep, info=info)


def select_deployment(data: Any, columns: Columns, scale: StateScale,
                      kinds: Sequence[ForecasterKind] | None = None,
                      histories: Sequence[int] = (2, 4, 8), cv: int = 3, horizon: int = 52,
                      threshold: float | None = None, missing_action: str = "keep",
                      random_state: RandomState = 0, progress: bool = False
                      ) -> tuple[NextStateForecaster, Deployment, ForecasterSelection]:
    """Choose the forecaster kind and history on a history file, then fit the chosen one.

    :func:`forecast.select_forecaster` compares every kind and history by the error of
    ``horizon``-step rollouts on arm-held-out folds; the chosen one is fitted on all arms
    as :func:`fit_deployment` fits (``tari fit --forecaster auto``).

    Parameters
    ----------
    data, columns, scale, threshold, missing_action
        As :func:`fit_deployment`.
    kinds : sequence of {"arx", "gbm", "knn"}, optional
        Default all of :data:`forecast.FORECASTERS`.
    histories : sequence of int, default=(2, 4, 8)
    cv : int, default=3
        Folds of arms.
    horizon : int, default=52
        Steps of each scored rollout (TARI's default horizon).
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the folds and of the gradient-boosted model.
    progress : bool, default=False
        Show a progress bar (tqdm) on stderr.

    Returns
    -------
    forecaster : NextStateForecaster
    deployment : Deployment
    selection : forecast.ForecasterSelection

    Raises
    ------
    ValueError
        As :func:`fit_deployment` and :func:`forecast.select_forecaster`.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from forecast import StateScale
    >>> from policy import Columns
    >>> from policy.deploy.deployment import select_deployment
    >>> rng = np.random.default_rng(0)
    >>> df = pd.DataFrame({"id": np.repeat(np.arange(8), 12), "week": np.tile(np.arange(12), 8),
    ...                    "secs": rng.uniform(0, 120, 96).round(),
    ...                    "called": rng.integers(0, 2, 96)})
    >>> f, dep, sel = select_deployment(df, Columns("id", "week", "secs", "called"),
    ...                                 StateScale(0, 120), kinds=["arx", "knn"],
    ...                                 histories=[1, 2], cv=4, horizon=3)
    >>> (dep.forecaster, f.history) == sel.chosen
    True
    """
    dep = Deployment(columns, scale, None if threshold is None else float(threshold),
                     missing_action)
    if threshold is not None:
        dep.unit_threshold()
    panel = read_panel(data, columns, scale, missing_action)
    seed = as_seed(random_state)
    sel = select_forecaster(panel, kinds, histories, cv, horizon, columns.features, seed,
                            progress)
    model, dep = _fitted(panel, data, replace(dep, forecaster=sel.chosen[0]), sel.chosen[1],
                         seed)
    return model, dep, sel


def save_deployment(forecaster: NextStateForecaster, deployment: Deployment,
                    path: str | os.PathLike[str]) -> None:
    """Write the forecaster and its deployment description to one skops file."""
    save_model(forecaster, path, metadata={"deployment": deployment.to_dict()})


def load_deployment(path: str | os.PathLike[str]) -> tuple[NextStateForecaster, Deployment]:
    """Read a model file written by ``tari fit`` (or
    :func:`~policy.deploy.deployment.save_deployment`).

    Raises
    ------
    ValueError
        If the file is missing, corrupt, from another version, or is a forecaster file
        without the deployment description (written by :func:`forecast.save_model`).

    Examples
    --------
    >>> import os, tempfile
    >>> import pandas as pd
    >>> from forecast import StateScale
    >>> from policy import Columns, fit_deployment, load_deployment
    >>> from policy.deploy.deployment import save_deployment
    >>> df = pd.DataFrame({"id": [1] * 4, "week": range(4), "secs": [120, 90, 60, 30],
    ...                    "called": [0, 1, 0, 0]})
    >>> f, dep = fit_deployment(df, Columns("id", "week", "secs", "called"),
    ...                         StateScale(0, 120), history=2)
    >>> path = os.path.join(tempfile.mkdtemp(), "m.skops")
    >>> save_deployment(f, dep, path)
    >>> load_deployment(path)[1].columns.state
    'secs'
    """
    model, meta = load_model(path)
    try:
        dep = Deployment.from_dict(meta["deployment"])
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"model file {os.fspath(path)!r} has no column and scale description; "
                         "write it with `tari fit`") from None
    return model, dep
