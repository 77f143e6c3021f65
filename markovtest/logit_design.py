"""The regressions behind :mod:`markovtest.covariates`: the common sample of targets with
their covariates, the design of order h (context indicators, nested, plus covariates)
and one logistic fit with the Wald test of its extra context coefficients."""

from __future__ import annotations

import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ._typing import ActionContext
from .counts import Encoded, check_start, context_width, encode, target_cells
from .panel import Panel, as_panel

__all__ = ["Fit", "Sample", "build_sample", "fit_order"]

_ACTION_LAG = re.compile(r"a\[t(?:-(\d+))?\]$")


@dataclass(frozen=True)
class Sample:
    """The common sample of orders 0..order: one row per target."""

    context: np.ndarray     # order-``order`` context id of every target
    y: np.ndarray           # next state code
    arm: np.ndarray         # arm index
    x: np.ndarray           # covariates (n, p)
    names: list[str]        # covariate names
    enc: Encoded
    order: int
    start: int
    n_dropped: int          # targets left out for a missing covariate


@dataclass(frozen=True)
class Fit:
    """One logistic regression: its log-likelihood and the Wald test of its last block."""

    llf: float
    n_params: int
    wald: float
    wald_df: int
    note: str


def _covariate_columns(panel: Panel, name: str, extra: Mapping[str, Any], arm: np.ndarray,
                       pos: np.ndarray) -> tuple[list[str], np.ndarray]:
    """The column(s) of one covariate at every target (NaN where it is missing)."""
    if name in extra:
        arr = np.asarray(extra[name], dtype=float)
        if arr.shape != (panel.n_arms, panel.n_steps):
            raise ValueError(f"covariate_data[{name!r}] must have shape (n_arms, n_steps) = "
                             f"{(panel.n_arms, panel.n_steps)}; got {arr.shape}")
        return [name], arr[arm, pos - 1][:, None]
    if name == "trend":
        return [name], (pos / max(panel.n_steps - 1, 1)).astype(float)[:, None]
    m = _ACTION_LAG.match(name)
    if m:
        if panel.actions is None:
            raise ValueError(f"covariate {name!r} needs actions; none were given")
        lag = int(m.group(1) or 0)
        col = pos - 1 - lag
        vals = np.full(len(pos), np.nan)
        ok = col >= 0
        acts = np.asarray(panel.actions, dtype=float)[arm[ok], col[ok]]
        vals[ok] = np.where(acts < 0, np.nan, acts)
        return [name], vals[:, None]
    if panel.features is not None and name in panel.features.columns:
        col_ = panel.features[name]
        if pd.api.types.is_numeric_dtype(col_):
            return [name], col_.to_numpy(dtype=float)[arm][:, None]
        dummies = pd.get_dummies(col_.astype("category"), prefix=name, prefix_sep="=",
                                 drop_first=True, dtype=float)
        values = dummies.to_numpy()[arm]
        values[col_.isna().to_numpy()[arm]] = np.nan
        return list(dummies.columns), values
    known = ["trend", "a[t]", "a[t-1]", "..."] if panel.actions is not None else ["trend"]
    feats = [] if panel.features is None else list(panel.features.columns)
    raise ValueError(f"unknown covariate {name!r}: expected a feature column "
                     f"({', '.join(map(str, feats)) or 'the panel has none'}), a key of "
                     f"covariate_data, or one of {', '.join(map(str, known))}")


def build_sample(data: Any, order: int, covariates: Sequence[str], actions: Any,
                 action_context: ActionContext, start: int | None,
                 covariate_data: Mapping[str, Any] | None) -> Sample:
    """The targets of order ``order`` (context ids, next states, arms, covariates)."""
    if isinstance(covariates, str) or not all(isinstance(c, str) for c in covariates):
        raise ValueError(f"covariates must be a sequence of names; got {covariates!r}")
    start = check_start(start, order, "the largest order")
    panel = as_panel(data, actions)
    enc = encode(panel, None, action_context)
    cells, arm = target_cells(enc, order, start)
    # the kernel visits targets arm by arm in time order: np.nonzero of the same rule
    pos = _target_positions(enc, order, start)
    if len(pos) != len(cells):  # pragma: no cover - the two rules are one rule
        raise RuntimeError("target positions disagree with the counts' targets")
    names: list[str] = []
    cols = [np.empty((len(cells), 0))]
    for c in covariates:
        n, v = _covariate_columns(panel, c, covariate_data or {}, arm, pos)
        names += n
        cols.append(v)
    x = np.hstack(cols)
    keep = ~np.isnan(x).any(axis=1)
    if not keep.any():
        raise ValueError(f"no targets: no trajectory has {order + 1} consecutive observed "
                         f"states at or after index {start} with every covariate observed")
    return Sample(cells[keep] // enc.k, cells[keep] % enc.k, arm[keep], x[keep], names, enc,
                  order, start, int((~keep).sum()))


def _target_positions(enc: Encoded, order: int, start: int) -> np.ndarray:
    """Time index of every target, in the counts' order (arm-major, time increasing)."""
    ok = enc.codes >= 0
    need = ok.copy()
    for j in range(1, order + 1):
        need[:, j:] &= ok[:, :-j]
        need[:, :j] = False
    acts_ok = enc.acts >= 0
    if enc.mode == "current":
        need[:, 1:] &= acts_ok[:, :-1]
        need[:, :1] = False
    elif enc.mode == "history":
        for j in range(1, order + 1):
            need[:, j:] &= acts_ok[:, :-j]
    need[:, :start] = False
    return np.nonzero(need)[1]


def _design(s: Sample, h: int) -> tuple[np.ndarray, int, str]:
    """Design of order h: context indicators (those of order h-1, then one per further
    extension to order h), the covariates; the number of extension columns; an empty-cell
    note (then no design)."""
    k, mode = s.enc.k, s.enc.mode
    ctx = s.context % context_width(k, h, mode)
    levels, inv = np.unique(ctx, return_inverse=True)
    cells = np.zeros((len(levels), k), dtype=np.int64)
    np.add.at(cells, (inv, s.y), 1)
    empty = np.flatnonzero((cells == 0).any(axis=1))
    if len(empty):
        return np.empty((0, 0)), 0, (
            f"{len(empty)} of {len(levels)} order-{h} contexts never move to some state "
            "(an empty cell): the logistic MLE does not exist (its coefficients diverge); "
            "use a lower order, fewer states, or markov_test on the counts")
    if h == 0:
        return np.hstack([np.eye(len(levels))[inv], s.x]), 0, ""
    low = ctx % context_width(k, h - 1, mode)
    low_levels, low_inv = np.unique(low, return_inverse=True)
    first: dict[int, int] = {}
    for lev in levels:   # the smallest extension of each order-(h-1) context is its base
        first.setdefault(lev % context_width(k, h - 1, mode), lev)
    ext = [lev for lev in levels if first[lev % context_width(k, h - 1, mode)] != lev]
    ext_cols = (ctx[:, None] == np.array(ext, dtype=np.int64)[None, :]).astype(float)
    return np.hstack([np.eye(len(low_levels))[low_inv], ext_cols, s.x]), len(ext), ""


def fit_order(s: Sample, h: int, cov_type: str) -> Fit:
    """Fit order h (nested parameterisation); Wald test of its extension columns."""
    x, n_ext, note = _design(s, h)
    if note:
        return Fit(np.nan, 0, np.nan, 0, note)
    rank = np.linalg.matrix_rank(x)
    if rank < x.shape[1]:
        return Fit(np.nan, 0, np.nan, 0, f"the design has rank {rank} < {x.shape[1]} "
                   "columns: a covariate is collinear with the context indicators")
    k = s.enc.k
    # here, not at the top: statsmodels takes about a second to import, which every
    # command line run would pay (markovtest.arx does the same)
    from statsmodels.discrete.discrete_model import Logit, MNLogit

    model = Logit(s.y, x) if k == 2 else MNLogit(s.y, x)
    kw: dict[str, Any] = ({"cov_type": "cluster", "cov_kwds": {"groups": s.arm}}
                          if cov_type == "cluster" else {})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = model.fit(method="newton", maxiter=200, disp=0, **kw)
    prob = np.asarray(res.predict())
    p_obs = (np.where(s.y == 1, prob, 1 - prob) if k == 2
             else prob[np.arange(len(s.y)), s.y])
    bad = [str(w.message) for w in caught]
    if not res.mle_retvals.get("converged", True) or bad or p_obs.min() < 1e-10:
        return Fit(np.nan, 0, np.nan, 0, "perfect or quasi-perfect prediction (the fitted "
                   "probability of an observed transition is 0 or the fit did not converge"
                   + (f": {bad[0]}" if bad else "") + "): the logistic MLE does not exist; "
                   "drop the covariate that separates the states or lower the order")
    n_params = x.shape[1] * (k - 1)
    if not n_ext:
        return Fit(float(res.llf), n_params, np.nan, 0, "")
    p = x.shape[1]   # columns: order h-1 indicators, the n_ext extensions, covariates
    ext = np.arange(p - s.x.shape[1] - n_ext, p - s.x.shape[1])
    idx = np.concatenate([ext + e * p for e in range(k - 1)])   # statsmodels: eq.-major
    beta = np.ravel(np.asarray(res.params).T)[idx]
    cov = np.asarray(res.cov_params())[np.ix_(idx, idx)]
    n_clusters = len(np.unique(s.arm))
    if cov_type == "cluster" and len(idx) > n_clusters - 1:
        return Fit(float(res.llf), n_params, np.nan, len(idx),
                   f"{len(idx)} restrictions but {n_clusters} arms: the cluster-robust "
                   "covariance has rank at most arms - 1, so no Wald test")
    model_cov = np.asarray(res.normalized_cov_params)[np.ix_(idx, idx)]
    if np.linalg.eigvalsh(cov).min() <= 1e-8 * np.linalg.eigvalsh(model_cov).max():
        return Fit(float(res.llf), n_params, np.nan, len(idx),
                   "the covariance of the extra context coefficients is (near) singular "
                   "(with cov_type='cluster': the arms' score sums are nearly collinear)")
    wald = float(beta @ np.linalg.solve(cov, beta))
    return Fit(float(res.llf), n_params, wald, len(idx), "")
