"""The reading map: TARI's lead over the Whittle variants across the experiment's unknowns.

The paper leaves several choices of its synthetic experiment open: the agents' feature
(its form and noise), the Whittle baseline's number of clusters, the training population,
the reward of a Whittle bin and how unseen transitions are filled. :func:`reading_map`
sweeps them (one at a time around the defaults, plus the feature's noise x form grid) and
says at each point whether the paper's pattern appears (:func:`matches_paper`).
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Mapping, Sequence
from numbers import Real
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from markovtest.files import write_file
from markovtest.seeds import RandomState
from policy.core.base import Policy
from policy.core.budget import check_budget
from policy.core.exceptions import NonIndexableWarning
from policy.core.report import markdown_table
from policy.core.runs import run_jobs
from policy.core.whittle_policy import WHITTLE_REWARDS, WHITTLE_UNSEEN, WhittlePolicy
from policy.synthetic.agents import SyntheticConfig, feature_columns
from policy.synthetic.reproduce import PAPER, policies
from policy.synthetic.simulation import simulate

__all__ = ["MAP_AXES", "MAP_BASELINES", "MAP_DEFAULTS", "MAP_EXTRA", "MAP_GRIDS", "matches_paper",
           "plot_reading_map", "reading_map", "reading_points", "write_reading_map"]

#: The readings of the default point: the text's (the reproduction's defaults).
MAP_DEFAULTS: dict[str, Any] = {"feature": "type", "feature_noise": 0.25, "n_clusters": 3,
                                "n_train": 1000, "reward": "share", "unseen": "pooled"}
#: The values each axis takes in the one-at-a-time sweep.
MAP_AXES: dict[str, tuple[Any, ...]] = {
    "feature_noise": (0.25, 0.6, 1.0, 1.5),
    "feature": ("type", "index"),
    "n_clusters": (1, 2, 3, 6),
    "n_train": (90, 300, 1000, 3000),
    "reward": WHITTLE_REWARDS,
    "unseen": WHITTLE_UNSEEN,
}
#: Pairs of axes swept as a full product (the rest one at a time).
MAP_GRIDS: tuple[tuple[str, str], ...] = (("feature_noise", "feature"),)
#: Combinations beyond the one-at-a-time sweep (changes from the defaults): a noisy feature
#: (where TARI's leads over Whittle are largest) with the fill and the population that should
#: penalise finer Whittle bins most; one and two clusters with the other Whittle readings.
MAP_EXTRA: tuple[dict[str, Any], ...] = (
    {"feature_noise": 1.0, "unseen": "uniform"},
    {"feature_noise": 1.5, "unseen": "uniform"},
    {"feature_noise": 1.5, "unseen": "uniform", "n_train": 300},
    {"feature_noise": 1.5, "reward": "indicator"},
    {"feature_noise": 1.5, "n_clusters": 6, "unseen": "uniform"},
    {"n_clusters": 2, "unseen": "uniform"},
    {"n_clusters": 2, "reward": "indicator"},
    {"n_clusters": 1, "unseen": "uniform"},
    {"n_clusters": 1, "reward": "indicator"},
)
#: The policies TARI is compared with at every point, in the columns' order.
MAP_BASELINES = ("Whittle", "Whittle 5 bins", "Whittle 9 bins", "Whittle h=2", "Whittle h=3",
                 "Whittle h=5", "round-robin", "random")
_PAPER_MEAN = pd.concat([t["mean"] for t in PAPER.values()]).groupby(level=0).first()
_WHITTLE_SETTINGS = ("n_clusters", "reward", "unseen")


def _check_value(axis: str, value: Any) -> None:
    choices = {"feature": ("type", "index"), "reward": WHITTLE_REWARDS,
               "unseen": WHITTLE_UNSEEN}
    if axis in choices:
        allowed = choices[axis]
        if value not in allowed:
            raise ValueError(f"axis {axis!r}: value must be one of "
                             f"{', '.join(map(repr, allowed))}; got {value!r}")
    elif axis == "feature_noise":
        if isinstance(value, bool) or not isinstance(value, Real) or not float(value) >= 0:
            raise ValueError(f"axis 'feature_noise': value must be a number >= 0; got {value!r}")
    elif isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"axis {axis!r}: value must be a positive integer; got {value!r}")


def _check_axes(readings: Mapping[str, Any], what: str) -> None:
    unknown = [a for a in readings if a not in MAP_DEFAULTS]
    if unknown:
        raise ValueError(f"unknown {what} {', '.join(map(repr, unknown))}; choose from "
                         f"{', '.join(MAP_DEFAULTS)}")


def reading_points(axes: Mapping[str, Sequence[Any]] | None = None,
                   grids: Sequence[tuple[str, str]] = MAP_GRIDS,
                   extra: Sequence[Mapping[str, Any]] = (),
                   centre: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """The points of the map: the centre, each axis one at a time, each grid's product.

    Parameters
    ----------
    axes : dict of str to sequence, optional
        Values of each axis (names of ``MAP_DEFAULTS``); default ``MAP_AXES``. An axis left
        out stays at its default.
    grids : sequence of (str, str), default=MAP_GRIDS
        Pairs of axes whose values are swept as a full product.
    extra : sequence of dict, default=()
        Further points, each given by its changes from the centre.
    centre : dict, optional
        The centre's changes from ``MAP_DEFAULTS`` (default none: the text's readings).

    Returns
    -------
    list of dict
        Every point's full readings, the centre first, without repeats.

    Raises
    ------
    ValueError
        If an axis name or value is unknown or out of range, or a grid names an axis not
        in ``axes``.

    Examples
    --------
    >>> from policy.synthetic.reading_map import reading_points
    >>> pts = reading_points({"n_clusters": (1, 3), "unseen": ("pooled", "stay")}, grids=())
    >>> [(p["n_clusters"], p["unseen"]) for p in pts]
    [(3, 'pooled'), (1, 'pooled'), (3, 'stay')]
    """
    axes = MAP_AXES if axes is None else axes
    centre = {} if centre is None else centre
    _check_axes(axes, "axis")
    for point in (*extra, centre):
        _check_axes(point, "axis")
    for axis, values in [*axes.items(),
                         *((a, [v]) for p in (*extra, centre) for a, v in p.items())]:
        if isinstance(values, (str, bytes)) or not len(values):
            raise ValueError(f"axis {axis!r}: give a non-empty sequence of values; got "
                             f"{values!r}")
        for value in values:
            _check_value(axis, value)
    changes: list[dict[str, Any]] = [{}]
    for pair in grids:
        missing = [a for a in pair if a not in axes]
        if missing:
            raise ValueError(f"grid {pair!r} names axes not swept: {', '.join(missing)}")
        changes += [dict(zip(pair, combo, strict=True)) for combo in
                    itertools.product(*(axes[a] for a in pair))]
    changes += [{axis: v} for axis, values in axes.items() for v in values]
    changes += [dict(p) for p in extra]
    out: list[dict[str, Any]] = []
    for change in changes:
        point = {**MAP_DEFAULTS, **centre, **change}
        if point not in out:
            out.append(point)
    return out


def _label(point: Mapping[str, Any], centre: Mapping[str, Any]) -> str:
    changed = [f"{a}={v}" for a, v in point.items() if v != centre[a]]
    return ", ".join(changed) or "centre"


def _point_policies(point: Mapping[str, Any], horizon: int,
                    forecaster: Any = "gbm") -> dict[str, Policy]:
    feats = feature_columns(SyntheticConfig(feature=point["feature"]))
    pols = policies(feats, horizon=horizon, forecaster=forecaster, oracle=False)
    out = {name: pols[name] for name in ("TARI", *MAP_BASELINES)}
    for pol in out.values():
        if isinstance(pol, WhittlePolicy):
            for name in _WHITTLE_SETTINGS:
                setattr(pol, name, point[name])
    return out


def _one_point(point: dict[str, Any], n_arms: int, budget: int, horizon: int, runs: int,
               random_state: RandomState, n_jobs: int, tolerance: float,
               forecaster: Any) -> dict[str, Any]:
    cfg = {"feature": point["feature"], "feature_noise": point["feature_noise"]}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonIndexableWarning)
        res = simulate(_point_policies(point, horizon, forecaster), n_arms=n_arms, budget=budget,
                       horizon=horizon, runs=runs, random_state=random_state,
                       n_train=point["n_train"], n_jobs=n_jobs,
                       train_config=SyntheticConfig(**cfg),
                       test_config=SyntheticConfig.test(**cfg))
    for w in caught:  # anything else is the caller's to see
        if not issubclass(w.category, NonIndexableWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    imp = res.improvement("TARI")
    row: dict[str, Any] = dict(point)
    for name in MAP_BASELINES:
        row[f"vs {name}"] = float(imp.loc[name, "mean"])
        row[f"vs {name} low"] = float(imp.loc[name, "ci_low"])
        row[f"vs {name} high"] = float(imp.loc[name, "ci_high"])
    row["TARI (%)"] = float(res.curves()["TARI"].mean())
    row["non-indexable fits"] = sum(issubclass(w.category, NonIndexableWarning)
                                    for w in caught)
    row.update(matches_paper(pd.Series({n: row[f"vs {n}"] for n in MAP_BASELINES}),
                             tolerance))
    return row


def matches_paper(leads: pd.Series, tolerance: float = 0.5) -> dict[str, bool]:
    """Whether TARI's leads (mean over steps, %) show the paper's pattern and headline.

    ``pattern``: the order of the paper's three tables (means), every lead positive and

    * bins: lead over binary Whittle < lead over 5 bins < lead over 9 bins;
    * history: lead over binary Whittle < lead over each of h = 2, 3, 5, and the lead
      over h = 5 the largest of the three;
    * algorithms: lead over binary Whittle < lead over round-robin < lead over random.

    ``headline``: the lead over binary Whittle within ``tolerance`` (relative) of the
    paper's +44.2 %, i.e. in [44.2 (1 - tolerance), 44.2 (1 + tolerance)].
    ``matches``: both.

    Parameters
    ----------
    leads : pandas.Series
        TARI's lead over each of ``MAP_BASELINES`` (%), indexed by their names.
    tolerance : float, default=0.5

    Returns
    -------
    dict
        ``pattern``, ``headline`` and ``matches`` (bool).

    Raises
    ------
    ValueError
        If a baseline is missing or ``tolerance`` is not in [0, 1].

    Examples
    --------
    >>> from policy.synthetic.reading_map import matches_paper
    >>> from policy.synthetic.reproduce import PAPER
    >>> import pandas as pd
    >>> paper = pd.concat([t["mean"] for t in PAPER.values()]).groupby(level=0).first()
    >>> matches_paper(paper)
    {'pattern': True, 'headline': True, 'matches': True}
    >>> matches_paper(paper.replace({138.1: 100.0}))["pattern"]
    False
    """
    missing = [n for n in MAP_BASELINES if n not in leads.index]
    if missing:
        raise ValueError(f"leads lack the baseline(s) {', '.join(missing)}")
    if not 0 <= tolerance <= 1:
        raise ValueError(f"tolerance must be in [0, 1]; got {tolerance!r}")
    w = float(leads["Whittle"])
    hist = [float(leads[f"Whittle h={h}"]) for h in (2, 3, 5)]
    pattern = bool(
        (leads[list(MAP_BASELINES)] > 0).all()
        and w < leads["Whittle 5 bins"] < leads["Whittle 9 bins"]
        and all(w < x for x in hist) and hist[2] == max(hist)
        and w < leads["round-robin"] < leads["random"])
    paper = float(_PAPER_MEAN["Whittle"])
    headline = bool(paper * (1 - tolerance) <= w <= paper * (1 + tolerance))
    return {"pattern": pattern, "headline": headline, "matches": pattern and headline}


def reading_map(axes: Mapping[str, Sequence[Any]] | None = None,
                grids: Sequence[tuple[str, str]] = MAP_GRIDS,
                extra: Sequence[Mapping[str, Any]] = MAP_EXTRA,
                centre: Mapping[str, Any] | None = None, runs: int = 3,
                random_state: RandomState = 0, n_jobs: int = 1, n_arms: int = 90,
                budget: int = 9, horizon: int = 52, tolerance: float = 0.5,
                forecaster: Any = "gbm", progress: bool = False) -> pd.DataFrame:
    """TARI's lead over every Whittle variant and the simple baselines at each reading.

    At every point of :func:`reading_points` one :func:`~policy.simulate` call runs TARI
    and ``MAP_BASELINES`` on the same agents and random draws (common random numbers;
    the same ``random_state`` at every point). The readings are

    * ``feature``, ``feature_noise``: the agents' feature, its form and noise sd
      (:class:`~policy.SyntheticConfig`, training and test agents alike);
    * ``n_clusters``, ``reward``, ``unseen``: the Whittle baselines' number of k-means
      clusters, reward of a bin and fill of unseen transitions
      (:class:`~policy.WhittlePolicy`);
    * ``n_train``: the training population (every policy's).

    Parameters
    ----------
    axes, grids, extra, centre
        The points (:func:`reading_points`).
    runs : int, default=3
        Independent runs per point.
    random_state : int, numpy.random.Generator or None, default=0
    n_jobs : int, default=1
        Runs of a point in parallel processes (the results do not depend on it).
    n_arms, budget, horizon : int, default=90, 9, 52
    tolerance : float, default=0.5
        Of the headline (:func:`matches_paper`).
    forecaster : {"gbm", "knn", "arx"} or NextStateForecaster, default="gbm"
        TARI's forecaster (:func:`~policy.synthetic.reproduce.policies`).
    progress : bool, default=False
        A progress bar over the points.

    Returns
    -------
    pandas.DataFrame
        One row per point, indexed by its changes from the centre (``"centre"``): the
        readings; ``vs <baseline>`` TARI's relative lead (mean over steps, %,
        :meth:`~policy.SimulationResults.improvement`) with ``low`` and ``high`` its 95 %
        jackknife interval; ``TARI (%)`` its mean engagement; ``non-indexable fits``
        how many Whittle fits (of ``runs`` x 6) had a non-indexable cluster (their
        :class:`~policy.core.exceptions.NonIndexableWarning` is counted here, not
        raised; those arms are ranked by the sweep's values); ``pattern``,
        ``headline``, ``matches`` (:func:`matches_paper`).

    Raises
    ------
    ValueError
        If an axis name or value is unknown, or a count or the budget is out of range.

    Examples
    --------
    >>> from policy.synthetic.reading_map import reading_map
    >>> tab = reading_map({"unseen": ("pooled", "stay")}, (), (), centre={"n_train": 60},
    ...                   runs=2, n_arms=12, budget=2, horizon=4, forecaster="knn")
    >>> tab.index.tolist(), bool(tab.loc["unseen=stay", "vs random"] == tab.loc[
    ...     "centre", "vs random"])
    (['centre', 'unseen=stay'], True)
    """
    check_budget(budget, n_arms)
    points = reading_points(axes, grids, extra, centre)
    if not 0 <= tolerance <= 1:
        raise ValueError(f"tolerance must be in [0, 1]; got {tolerance!r}")
    rows = run_jobs(_one_point, [(p, n_arms, budget, horizon, runs, random_state, n_jobs,
                                  tolerance, forecaster) for p in points],
                    progress=progress, desc="points", unit="point")
    return pd.DataFrame(rows, index=pd.Index([_label(p, points[0]) for p in points],
                                             name="reading"))


def plot_reading_map(table: pd.DataFrame) -> Any:
    """TARI's lead over the Whittle variants at each point, the paper's values dashed.

    Two panels, bins (binary, 5, 9) and history (binary, h = 2, 3, 5), one marker per
    variant and point with its interval; the lead axis is linear from -100 to +100 % and
    logarithmic beyond.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import pandas as pd
    >>> from policy.synthetic.reading_map import MAP_BASELINES, plot_reading_map
    >>> cols = {f"vs {n}{s}": [1.0] for n in MAP_BASELINES for s in ("", " low", " high")}
    >>> fig = plot_reading_map(pd.DataFrame(cols, index=["centre"]))
    >>> len(fig.axes)
    2
    """
    import matplotlib.pyplot as plt

    panels = {"bins": ("Whittle", "Whittle 5 bins", "Whittle 9 bins"),
              "history": ("Whittle", "Whittle h=2", "Whittle h=3", "Whittle h=5")}
    n = len(table)
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.32 * n + 2.2), sharey=True,
                             layout="constrained")
    y = np.arange(n)
    for ax, (title, names) in zip(axes, panels.items(), strict=True):
        for i, name in enumerate(names):
            mean = table[f"vs {name}"].to_numpy(dtype=float)
            err = np.abs(np.vstack([mean - table[f"vs {name} low"].to_numpy(dtype=float),
                                    table[f"vs {name} high"].to_numpy(dtype=float) - mean]))
            off = (i - (len(names) - 1) / 2) * 0.18
            line = ax.errorbar(mean, y + off, xerr=np.nan_to_num(err), fmt="o", ms=4,
                               capsize=2, lw=1, label=name)
            ax.axvline(float(_PAPER_MEAN[name]), ls="--", lw=1,
                       color=line.lines[0].get_color())
        ax.axvline(0, color="black", lw=0.8)
        ax.set_xscale("symlog", linthresh=100)  # linear to +-100 %, the outliers compressed
        ticks = [-100, -50, 0, 50, 100, 1000]
        ax.set_xticks(ticks, [f"{t:+d}" if t else "0" for t in ticks], fontsize="small")
        ax.set_title(f"TARI over Whittle, {title} (dashed: the paper's)", fontsize="medium")
        ax.set_xlabel("TARI's lead, mean over steps (%; log scale beyond 100)")
        ax.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.09),
                  ncol=2)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, table.index.tolist(), fontsize="small")
    axes[0].invert_yaxis()
    return fig


def write_reading_map(table: pd.DataFrame, out: Path) -> str:
    """Write the map's files to ``out``; return the short table as Markdown.

    ``reading_map.csv``: the whole table, leads rounded to 0.1; ``reading_map_leads.csv``: the
    readings that change from the centre, the leads (means) and the verdicts;
    ``reading_map.png``: :func:`plot_reading_map` of the rounded table (so the figure can be
    redrawn from the CSV).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import pandas as pd
    >>> from policy.synthetic.reading_map import MAP_BASELINES, write_reading_map
    >>> cols = {f"vs {n}{s}": [1.0] for n in MAP_BASELINES for s in ("", " low", " high")}
    >>> t = pd.DataFrame(cols, index=pd.Index(["centre"], name="reading"))
    >>> folder = Path(tempfile.mkdtemp())
    >>> print(write_reading_map(t, folder).splitlines()[4])
    | centre | 1.0 | 1.0 | 1.0 | 1.0 | 1.0 | 1.0 | 1.0 | 1.0 |
    >>> sorted(p.name for p in folder.iterdir())
    ['reading_map.csv', 'reading_map.png', 'reading_map_leads.csv']
    """
    out.mkdir(parents=True, exist_ok=True)
    rounded = table.copy()  # the leads to 0.1; the readings as they are
    leads = [c for c in table.columns if c not in MAP_DEFAULTS]
    rounded[leads] = table[leads].round(1)
    write_file(out / "reading_map.csv", rounded.to_csv)
    short = rounded[[c for c in rounded.columns if c.startswith("vs ")
                     and not c.endswith((" low", " high"))]
                    + [c for c in ("non-indexable fits", "pattern", "headline", "matches")
                       if c in rounded.columns]]
    write_file(out / "reading_map_leads.csv", short.to_csv)
    fig = plot_reading_map(rounded)
    write_file(out / "reading_map.png", lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    return "\n".join(["## Reading map: TARI's lead (%) at each reading", "",
                      markdown_table(short), "", "![reading map](reading_map.png)"])
