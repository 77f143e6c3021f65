"""Iterated multi-step forecasts for all arms at once."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from sklearn.utils.validation import check_is_fitted

from markovtest import Panel

from .forecasters import NextStateForecaster
from .registry import FORECASTERS
from .windows import check_unit_states, feature_matrix, require_actions

__all__ = ["StartWindows", "RolloutResults", "start_windows", "window_status", "rollout",
           "compile_ahead"]


@dataclass(frozen=True)
class StartWindows:
    """The windows every arm's forecast starts from (all blocks most recent first).

    Attributes
    ----------
    states : numpy.ndarray, shape (n_arms, history)
        ``s[t], s[t-1], ...``.
    actions : numpy.ndarray, shape (n_arms, history - 1)
        ``a[t-1], a[t-2], ...``.
    features : numpy.ndarray, shape (n_arms, n_features), optional
    step : numpy.ndarray of int, shape (n_arms,)
        The current step t of each arm.
    arms : numpy.ndarray, shape (n_arms,)
        Arm identifiers.

    Examples
    --------
    >>> import numpy as np
    >>> from forecast import StartWindows
    >>> h = StartWindows(np.array([[0.5, 0.6]]), np.array([[0.0]]), None, np.array([1]),
    ...             np.array(["a"]))
    >>> h.states.shape
    (1, 2)
    """

    states: np.ndarray

    actions: np.ndarray
    features: np.ndarray | None
    step: np.ndarray
    arms: np.ndarray


def window_rows(forecaster: NextStateForecaster, panel: Panel
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each arm's last window, its last observed step, and why it is unusable ("" if usable).

    Returns
    -------
    states, actions : numpy.ndarray
        The last ``history`` states (newest first) and the actions between them.
    last : numpy.ndarray of int
        Each arm's last observed step (-1 if none).
    reason : numpy.ndarray of str
        Why the arm's window cannot start a forecast; ``""`` where it can.
    arms : numpy.ndarray
        The arm identifiers.

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from forecast.rollout import window_rows
    >>> from markovtest import as_panel
    >>> panel = as_panel([[0.9, 0.8, 0.7, 0.6], [0.5, 0.4, 0.3, 0.2]], [[0, 1, 0, 0]] * 2)
    >>> f = ARXForecaster(history=2).fit(panel)
    >>> states, actions, last, reason, arms = window_rows(f, as_panel([[0.5, 0.6]], [[1, 0]]))
    >>> states.tolist(), actions.tolist(), last.tolist(), reason.tolist()
    ([[0.6, 0.5]], [[1.0]], [1], [''])
    """
    layout = forecaster.layout_
    check_unit_states(panel)
    acts = require_actions(panel)
    h = layout.history
    observed = ~np.isnan(panel.states)
    has = observed.any(axis=1)
    last = np.where(has, panel.n_steps - 1 - np.argmax(observed[:, ::-1], axis=1), -1)
    cols = last[:, None] - np.arange(h)[None, :]
    rows = np.arange(panel.n_arms)[:, None]
    safe = np.clip(cols, 0, None)
    states = panel.states[rows, safe]
    actions = acts[rows, safe[:, 1:]].astype(float) if h > 1 else np.empty((panel.n_arms, 0))
    reason = np.full(panel.n_arms, "", dtype=object)
    short = has & ((last < h - 1) | np.isnan(states).any(axis=1))
    reason[short] = f"fewer than {h} consecutive observed states ending at the last one"
    if layout.action_history:
        no_act = has & ~short & (actions < 0).any(axis=1)
        reason[no_act] = f"a missing action among the {h - 1} steps before the last state"
    reason[~has] = "no observed state"
    return states, actions, last, reason, panel.arms


def window_status(forecaster: NextStateForecaster, panel: Panel) -> np.ndarray:
    """Why each arm's history cannot start a forecast ("" where it can).

    Parameters
    ----------
    forecaster : NextStateForecaster
        A fitted forecaster (its layout says how much history is needed).
    panel : markovtest.Panel
        Trajectories up to now.

    Returns
    -------
    numpy.ndarray of str, shape (n_arms,)
        Empty for a usable arm, otherwise the reason.

    Examples
    --------
    >>> from markovtest import as_panel
    >>> from forecast import ARXForecaster
    >>> from forecast.rollout import window_status
    >>> f = ARXForecaster(history=2).fit(as_panel([[0.9, 0.8, 0.7, 0.6]] * 3,
    ...                                           actions=[[0, 1, 0, 0]] * 3))
    >>> window_status(f, as_panel([[0.7, 0.6], [0.5, None]], actions=[[0, 0], [0, 0]])).tolist()
    ['', 'fewer than 2 consecutive observed states ending at the last one']
    """
    return window_rows(forecaster, panel)[3]


def start_windows(forecaster: NextStateForecaster, panel: Panel) -> StartWindows:
    """Each arm's last ``history`` observed states and actions, ending at its last observed state.

    Parameters
    ----------
    forecaster : NextStateForecaster
        A fitted forecaster (its layout says how much history is needed).
    panel : markovtest.Panel
        Trajectories up to now.

    Returns
    -------
    StartWindows

    Raises
    ------
    ValueError
        If an arm's history is too short or has a gap (the first such arms are named).

    See Also
    --------
    forecast.rollout.window_status : Which arms are usable, and why the others are not.

    Examples
    --------
    >>> from markovtest import as_panel
    >>> from forecast import ARXForecaster, start_windows
    >>> p = as_panel([[0.9, 0.8, 0.7], [0.6, 0.5, None]], actions=[[0, 1, 0], [1, 0, 0]])
    >>> f = ARXForecaster(history=2).fit(as_panel([[0.9, 0.8, 0.7, 0.6]] * 3,
    ...                                           actions=[[0, 1, 0, 0]] * 3))
    >>> h = start_windows(f, p)
    >>> h.states.tolist(), h.actions.tolist(), h.step.tolist()
    ([[0.7, 0.8], [0.5, 0.6]], [[1.0], [1.0]], [2, 1])
    """
    states, actions, last, reason, arms = window_rows(forecaster, panel)
    bad = reason != ""
    if bad.any():
        h = forecaster.layout_.history
        raise ValueError(
            f"{int(bad.sum())} arm(s) lack {h} consecutive observed states"
            f"{' and actions' if forecaster.layout_.action_history else ''} ending at their "
            f"last observation (e.g. arm {', '.join(map(repr, arms[bad][:3].tolist()))}); the "
            "history is too short"
        )
    return StartWindows(states, actions, feature_matrix(panel, forecaster.layout_), last, arms)


@dataclass(frozen=True)
class RolloutResults:
    """Forecast paths of every arm under its action plan.

    Attributes
    ----------
    paths : numpy.ndarray, shape (n_arms, horizon)
        ``paths[i, j]`` forecasts ``s[t+j+1]``; NaN after an arm stopped.
    stopped_at : numpy.ndarray of int, shape (n_arms,)
        The step ``j + 1`` of the first forecast below ``stop_below`` (``horizon + 1`` if
        none, or when ``stop_below`` is None).
    arms : numpy.ndarray
        Arm identifiers.

    Examples
    --------
    See :func:`rollout`.
    """

    paths: np.ndarray
    stopped_at: np.ndarray
    arms: np.ndarray


def check_horizon(horizon: Any) -> int:
    """The forecast horizon must be a positive integer."""
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
        raise ValueError(f"horizon must be a positive integer; got {horizon!r}")
    return int(horizon)


def _plan(plan: Any, n_arms: int, horizon: int) -> np.ndarray:
    if isinstance(plan, str):
        if plan == "never":
            return np.zeros((n_arms, horizon))
        if plan == "act-once":
            out = np.zeros((n_arms, horizon))
            out[:, 0] = 1
            return out
        raise ValueError(f"plan must be 'act-once', 'never' or an array; got {plan!r}")
    arr = np.asarray(plan, dtype=float)
    if arr.ndim == 1:
        arr = np.broadcast_to(arr, (n_arms, len(arr)))
    if arr.shape != (n_arms, horizon):
        raise ValueError(f"plan must have shape ({n_arms}, {horizon}); got {arr.shape}")
    if not ((arr == 0) | (arr == 1)).all():
        raise ValueError("plan actions must be 0 or 1")
    return arr


def rollout(
    forecaster: NextStateForecaster,
    history: Panel | StartWindows,
    plan: Any = "never",
    horizon: int = 52,
    stop_below: float | None = None,
    *,
    keep_paths: bool = True,
) -> RolloutResults:
    """Iterated multi-step forecasts for all arms at once under per-arm action plans.

    Each step makes one ``predict`` call on an (n_active_arms, n_columns) matrix, feeds the
    forecasts back as the newest states and the planned actions as the newest actions.
    With ``stop_below`` an arm leaves the batch after its first forecast below it (TARI's
    "steps until disengagement").

    Parameters
    ----------
    forecaster : NextStateForecaster
        A fitted forecaster.
    history : markovtest.Panel or StartWindows
        Trajectories up to now (each arm starts from its last observed state), or windows.
    plan : {"never", "act-once"} or array-like of shape (n_arms, horizon) or (horizon,)
        Actions ``a[t], a[t+1], ...``; ``"act-once"`` acts at the first step only.
    horizon : int, default=52
        Number of forecast steps.
    stop_below : float, optional
        Engagement threshold s*.
    keep_paths : bool, default=True
        ``False``: only ``stopped_at`` is wanted (TARI); ``paths`` is then an empty
        (n_arms, 0) array, which saves its memory.

    Returns
    -------
    RolloutResults

    Raises
    ------
    ValueError
        If the forecaster is not fitted, the history is too short, the plan is malformed,
        the horizon is not a positive integer, or a forecast is not a number (the first
        such arm is named: kNN gives one when an arm's window is infinitely far from every
        training window, as with a feature near 1e200).

    Examples
    --------
    >>> from markovtest import as_panel
    >>> from forecast import ARXForecaster, rollout
    >>> train = as_panel([[0.9, 0.8, 0.7, 0.6, 0.5, 0.4]] * 4, actions=[[0] * 6] * 4)
    >>> f = ARXForecaster(history=1, interactions=False).fit(train)
    >>> res = rollout(f, as_panel([[0.55]], actions=[[0]]), "never", horizon=4,
    ...               stop_below=0.35)
    >>> res.paths.round(2).tolist(), res.stopped_at.tolist()
    ([[0.45, 0.35, 0.25, nan]], [3])
    """
    horizon = check_horizon(horizon)
    check_is_fitted(forecaster, "layout_")
    hist = start_windows(forecaster, history) if isinstance(history, Panel) else history
    layout = forecaster.layout_
    n = len(hist.states)
    actions_plan = _plan(plan, n, horizon)
    model = _compiled(forecaster)
    if model is not None:
        return _compiled_rollout(forecaster, model, hist, actions_plan, stop_below, keep_paths)
    S = np.array(hist.states, dtype=float)
    A = np.array(hist.actions, dtype=float)
    step = np.asarray(hist.step, dtype=float).copy()
    paths = np.full((n, horizon if keep_paths else 0), np.nan)
    stopped = np.full(n, horizon + 1, dtype=np.int64)
    active = np.arange(n)
    for j in range(horizon):
        if active.size == 0:
            break
        a_now = actions_plan[active, j]
        X = layout.assemble(S, A, a_now, None if hist.features is None else
                            hist.features[active], step)
        with np.errstate(invalid="ignore"):     # a NaN forecast gets the error below
            pred = forecaster._predict(X)
        bad = np.isnan(pred)
        if bad.any():
            _not_a_number(hist, int(active[np.argmax(bad)]), j + 1)
        if keep_paths:
            paths[active, j] = pred
        S = np.hstack([pred[:, None], S[:, :-1]])
        A = np.hstack([a_now[:, None], A[:, :-1]]) if A.shape[1] else A
        step = step + 1
        if stop_below is not None:
            below = pred < stop_below
            stopped[active[below]] = j + 1
            keep = ~below
            active, S, A, step = active[keep], S[keep], A[keep], step[keep]
    return RolloutResults(paths, stopped, np.asarray(hist.arms))


def compile_ahead(forecaster: NextStateForecaster) -> threading.Thread:
    """Compile the forecaster's rollout kernel in a background thread, starting now.

    The first :func:`~forecast.rollout` in a process compiles the forecaster's numba kernel: seconds
    on the first run after install (the ARX kernel about 4 s on this project's test
    machine), a read of numba's cache later. A caller with other work before its first
    rollout (reading a file, as ``tari rank`` does) calls this first: most of the compiling
    (LLVM's, which releases the GIL) then runs beside that work, and the first rollout waits
    only for the rest (numba compiles a kernel once in a process, under its own lock).

    The thread makes one rollout of one made-up window (every state 0.5, no action, the
    fitted layout's features 0) through the same kernel and argument types as every real
    rollout of this forecaster, and keeps nothing from it. A forecaster without a compiled
    kernel takes the loop on ``predict`` for that one window. An error there is not raised
    (the real rollout raises its own).

    Parameters
    ----------
    forecaster : NextStateForecaster
        A fitted forecaster.

    Returns
    -------
    threading.Thread
        The started thread (a daemon: a process that stops does not wait for it).

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from forecast.rollout import compile_ahead
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> f = ARXForecaster(history=3).fit(simulate_agents(make_agents(20, random_state=0),
    ...                                                  random_state=0))
    >>> thread = compile_ahead(f)
    >>> thread.join()       # (a caller would do its other work instead)
    >>> thread.is_alive()
    False
    """
    check_is_fitted(forecaster, "layout_")
    layout = forecaster.layout_
    h = layout.history
    window = StartWindows(np.full((1, h), 0.5), np.zeros((1, h - 1)),
                          np.zeros((1, len(layout.features))) if layout.features else None,
                          np.array([h - 1]), np.array([0]))

    def run() -> None:
        try:
            rollout(forecaster, window, "act-once", 2, 0.0, keep_paths=False)
        except Exception:  # noqa: BLE001 - the real rollout raises it
            pass

    thread = threading.Thread(target=run, name="tari-compile-ahead", daemon=True)
    thread.start()
    return thread


def _compiled(forecaster: NextStateForecaster) -> tuple[Any, ...] | None:
    """The kernel and the model's arrays for the compiled rollout, or None where it cannot serve.

    Each forecaster kind (:data:`forecast.FORECASTERS`) compiles the fitted regressors it
    knows (its ``compile_rollout``); a forecaster with its own prediction (a subclass that
    overrides ``_predict``), or a regressor no kind compiles, takes the loop on ``predict``.
    """
    if type(forecaster)._predict is not NextStateForecaster._predict:
        return None
    reg, width = getattr(forecaster, "regressor_", None), len(forecaster.layout_.names)
    for kind in FORECASTERS.values():
        model = kind.compile_rollout(forecaster, reg, width)
        if model is not None:
            return model
    return None


def _compiled_rollout(forecaster: NextStateForecaster, model: tuple[Any, ...], hist: StartWindows,
                      plan: np.ndarray, stop_below: float | None,
                      keep_paths: bool) -> RolloutResults:
    """:func:`rollout` in one compiled pass over the arms (the same bits as the loop)."""
    layout = forecaster.layout_
    n, horizon = plan.shape
    f = (np.empty((n, 0)) if hist.features is None or not layout.features
         else np.ascontiguousarray(hist.features, dtype=float))
    paths = np.full((n, horizon if keep_paths else 0), np.nan)
    stopped = np.full(n, horizon + 1, dtype=np.int64)
    kernel, *arrays = model
    kernel(np.ascontiguousarray(hist.states, dtype=float),
           np.ascontiguousarray(hist.actions, dtype=float).reshape(n, -1),
           np.ascontiguousarray(plan, dtype=float), f,
           np.ascontiguousarray(hist.step, dtype=float), layout.action_history,
           layout.step_index,
           forecaster.target == "change", bool(forecaster.clip),
           np.nan if stop_below is None else float(stop_below), paths, stopped, *arrays)
    bad = np.flatnonzero(stopped < 0)       # the kernels' mark of a NaN forecast
    if bad.size:
        i = bad[np.lexsort((bad, -stopped[bad]))[0]]   # the loop's: earliest step, first arm
        _not_a_number(hist, int(i), int(-stopped[i]))
    return RolloutResults(paths, stopped, np.asarray(hist.arms))


def _not_a_number(hist: StartWindows, i: int, step: int) -> None:
    """The error of a forecast that is not a number (every path raises the same one)."""
    arm = hist.arms[i]
    arm = arm.item() if isinstance(arm, np.generic) else arm
    raise ValueError(
        f"arm {arm!r}: its forecast {step} step(s) ahead is not a number (its window is too "
        "far from every window the model was fitted on: are its states or features far "
        "outside the training data's range?)")
