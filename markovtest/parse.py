"""Reading a long table's columns: actions, states, the time grid, and their errors.

The rules every reader of a long-format table applies (:meth:`markovtest.Panel.from_frame`,
``tari rank`` block by block, the Dask engine), in one place, with one wording of errors.
"""

from __future__ import annotations

import difflib
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ._typing import StateType
from .exceptions import RareLabelWarning

__all__ = ["ACTION_SPELLINGS", "ADVICE", "MAX_INTEGER_SYMBOLS", "RARE_LABEL_COUNT",
           "RARE_LABEL_SHARE", "arm_time", "check_keys", "duplicate_message", "mixed_message",
           "odd_ones_out", "parse_actions", "parse_states", "rare_labels", "rows_text", "show",
           "time_grid"]

#: ``locate(mask)``: the arm and time of the first ``True`` cell of ``mask``, for messages.
Locate = Callable[[np.ndarray], str]

_TRUE = {"1", "true", "t", "yes"}
_FALSE = {"0", "false", "f", "no"}
#: The action spellings every reader accepts, for messages and --help.
ACTION_SPELLINGS = "1/0, true/false, t/f, yes/no (any case), or booleans"
#: Whole-number states with more distinct values than this are refused as symbols: they are
#: counts or measurements (seconds, steps) to discretise, not the alphabet of a chain.
MAX_INTEGER_SYMBOLS = 20
#: A categorical state seen at most this many times, and in under this share of the observed
#: states, beside a common one, is named by a RareLabelWarning (see :func:`rare_labels`).
RARE_LABEL_COUNT = 3
RARE_LABEL_SHARE = 0.005
#: Advice in messages, by key; the command-line tools replace it with their own flags
#: (see :func:`markovtest.cli.command_message`).
ADVICE = {
    "categorical": "pass state_type='categorical' to treat every value as a label",
    "discretize": "discretise them first with markovtest.discretize (threshold, bins or "
                  "quantiles)",
    "time_step": "give time_step (a pandas frequency such as '1D', '7D', 'W-MON' or 'MS') to "
                 "state the step between consecutive times",
}


def is_missing(values: np.ndarray) -> np.ndarray:
    return np.asarray(pd.isna(values), dtype=bool)


def show(value: Any) -> Any:
    """A numpy scalar as its Python value, for messages."""
    if isinstance(value, np.datetime64):
        return pd.Timestamp(value)
    return value.item() if isinstance(value, np.generic) else value


def rows_text(rows: Sequence[int] | np.ndarray, most: int = 3) -> str:
    """0-based row positions as a user counts them: data rows from 1, and CSV lines.

    Parameters
    ----------
    rows : sequence of int
        Positions from 0 in the whole table.
    most : int, default=3
        Positions shown; more are ``...``.

    Returns
    -------
    str

    Examples
    --------
    >>> from markovtest.parse import rows_text
    >>> rows_text([4])
    'row 5 of the data (line 6 of a CSV file, its header being line 1)'
    >>> print(rows_text([4, 8274, 9000, 9001]))
    rows 5, 8275, 9001, ... of the data (lines 6, 8276, 9002, ... of a CSV file, its header
    being line 1)
    """
    more = ", ..." if len(rows) > most else ""
    data = ", ".join(str(int(r) + 1) for r in rows[:most]) + more
    lines = ", ".join(str(int(r) + 2) for r in rows[:most]) + more
    s = "s" if len(rows) > 1 else ""
    return f"row{s} {data} of the data (line{s} {lines} of a CSV file, its header being line 1)"


def duplicate_message(arm: str, time: str, a: Any, t: Any, rows: np.ndarray) -> str:
    """The error of repeated (arm, time) rows: the pair, how often, and its first rows."""
    return (f"duplicate (arm, time) rows: {arm}={show(a)!r}, {time}={show(t)!r} appears "
            f"{len(rows)} times: {rows_text(rows)}")


def check_keys(df: pd.DataFrame, columns: Sequence[str], start: int = 0) -> None:
    """Refuse a missing value in the arm or time column, naming its row as the user counts it.

    Parameters
    ----------
    df : pandas.DataFrame
        A table, or a block of one.
    columns : sequence of str
        The columns that may not have a missing value (the arm and the time).
    start : int, default=0
        Position of ``df``'s first row in the whole table (for a block).

    Raises
    ------
    ValueError
        Naming the column and the first row with a missing value (:func:`rows_text`).

    Examples
    --------
    >>> import pandas as pd
    >>> from markovtest.parse import check_keys
    >>> check_keys(pd.DataFrame({"id": [1, None], "week": [0, 1]}), ["id", "week"], start=10)
    Traceback (most recent call last):
    ...
    ValueError: column 'id' has a missing value at row 12 of the data (line 13 of a CSV file, ...
    """
    for col in columns:
        missing = df[col].isna().to_numpy()
        if missing.any():
            row = start + int(np.flatnonzero(missing)[0])
            raise ValueError(f"column {col!r} has a missing value at {rows_text([row])}")


def where_first(arms: np.ndarray, steps: np.ndarray, mask: np.ndarray) -> str:
    i, j = np.argwhere(mask)[0]
    return f"arm {show(arms[i])!r}, time {show(steps[j])!r}"


def parse_actions(values: np.ndarray, name: str, locate: Locate | None = None) -> np.ndarray:
    """Map bool / 0-1 numbers / 'True'-'False' text to int8 with -1 for missing."""
    values = np.asarray(values, dtype=object) if values.dtype.kind in "OUS" else np.asarray(values)
    missing = is_missing(values)
    out = np.full(values.shape, -1, dtype=np.int8)
    if values.dtype.kind == "b":
        out[:] = values.astype(np.int8)
        return out
    if values.dtype.kind in "iuf":
        bad = ~missing & ~np.isin(values, (0, 1))
        if bad.any():
            first = show(values[bad].flat[0])
            where = f" ({locate(bad)})" if locate else ""
            raise ValueError(f"{name} must be 0 or 1 (accepted: {ACTION_SPELLINGS}); found "
                             f"{first!r}{where}")
        out[~missing] = values[~missing].astype(np.int8)
        return out
    flat = values.ravel()
    res = out.ravel()
    for idx in np.flatnonzero(~missing.ravel()):
        v = flat[idx]
        key = str(v).strip().lower()
        if isinstance(v, (bool, np.bool_)):
            res[idx] = int(v)
        elif isinstance(v, (int, float, np.integer, np.floating)) and v in (0, 1):
            res[idx] = int(v)
        elif key in _TRUE:
            res[idx] = 1
        elif key in _FALSE:
            res[idx] = 0
        else:
            bad = np.zeros(values.shape, dtype=bool)
            bad.ravel()[idx] = True
            where = f" ({locate(bad)})" if locate else ""
            raise ValueError(f"{name} must be 0 or 1 (accepted: {ACTION_SPELLINGS}); found "
                             f"{v!r}{where}")
    return res.reshape(values.shape)


def _where(locate: Locate | None, position: int, shape: tuple[int, ...]) -> str:
    """`` (arm ..., time ...)`` of the cell at ``position`` of the flattened column, or ``""``."""
    if locate is None:
        return ""
    mask = np.zeros(int(np.prod(shape)), dtype=bool)
    mask[position] = True
    return f" ({locate(mask.reshape(shape))})"


def arm_time(arm: Any, time: str, value: Any) -> str:
    """Where a row is, for messages: its arm and its time.

    Examples
    --------
    >>> from markovtest.parse import arm_time
    >>> arm_time("a25", "week", 34)
    "arm 'a25', week=34"
    """
    return f"arm {show(arm)!r}, {time}={show(value)!r}"


def _names_text(n_text: int, n_values: int, numeric: bool) -> bool:
    """Whether a mixed column's message names its text values (else its numbers)."""
    return numeric or n_text <= n_values - n_text


def mixed_message(n_text: int, n_values: int, shown: Sequence[str], numeric: bool = False,
                  labels: str = ADVICE["categorical"]) -> str:
    """How many of a state column's values are of its minority kind, the first, and what to do.

    Parameters
    ----------
    n_text : int
        Values (not missing) that do not read as numbers.
    n_values : int
        Values not missing.
    shown : sequence of str
        The first values named, each with where it is: the text values when ``numeric`` or
        when numbers are at least as many, else the numbers. ``...`` follows when there
        are more.
    numeric : bool, default=False
        The column must hold numbers (``state_type='numeric'``): the text values are named
        whatever their share.
    labels : str, default=ADVICE["categorical"]
        The advice when most values are text: how to read every value as a label.

    Returns
    -------
    str
        The count and the values named, then the advice that fits: fix these values when
        most are numbers, ``labels`` when most are text.

    Examples
    --------
    >>> from markovtest.parse import mixed_message
    >>> mixed_message(1, 3840, ["'4O' (arm 'a25', week=34)"])
    "1 of 3,840 values is text, '4O' (arm 'a25', week=34); fix these values"
    >>> print(mixed_message(3839, 3840, ["5 (arm 'a00', week=3)"]))
    1 of 3,840 values is a number, 5 (arm 'a00', week=3); pass state_type='categorical' to
    treat every value as a label
    """
    text = _names_text(n_text, n_values, numeric)
    n_odd = n_text if text else n_values - n_text
    examples = ", ".join(shown) + (", ..." if n_odd > len(shown) else "")
    verb = "is" if n_odd == 1 else "are"
    what = "text" if text else ("a number" if n_odd == 1 else "numbers")
    advice = "fix these values" if n_text <= n_values - n_text else labels
    return f"{n_odd:,} of {n_values:,} values {verb} {what}, {examples}; {advice}"


def odd_ones_out(present: np.ndarray, numbers: np.ndarray, positions: np.ndarray,
                 shape: tuple[int, ...], locate: Locate | None = None, most: int = 3,
                 numeric: bool = False, labels: str = ADVICE["categorical"]) -> str:
    """:func:`~markovtest.parse.mixed_message` of a column: its minority kind's first named.

    Parameters
    ----------
    present : numpy.ndarray
        The column's values that are not missing.
    numbers : numpy.ndarray of bool
        Which of ``present`` read as numbers.
    positions : numpy.ndarray of int
        Where each of ``present`` lies in the flattened column.
    shape : tuple of int
        The column's shape (of the masks given to ``locate``).
    locate : callable, optional
        ``locate(mask)``: the arm and time of the first ``True`` cell of ``mask``.
    most : int, default=3
        Values shown; more are ``...``.
    numeric, labels
        As :func:`~markovtest.parse.mixed_message`.

    Returns
    -------
    str

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest.parse import odd_ones_out
    >>> v = np.array([12, 40, "4O", 33], dtype=object)
    >>> odd_ones_out(v, np.array([True, True, False, True]), np.arange(4), (4,))
    "1 of 4 values is text, '4O'; fix these values"
    """
    text = int((~numbers).sum())
    odd = np.flatnonzero(~numbers if _names_text(text, len(present), numeric) else numbers)
    shown = [f"{show(present[i])!r}{_where(locate, positions[i], shape)}" for i in odd[:most]]
    return mixed_message(text, len(present), shown, numeric, labels)


def parse_states(
    values: np.ndarray, name: str, state_type: StateType, locate: Locate | None = None
) -> tuple[np.ndarray, tuple[Any, ...] | None]:
    """Return float states (NaN missing) and, for categorical input, the labels.

    A column mixing numbers and text (or text where numbers are required) is an error
    naming the values of the minority kind (:func:`odd_ones_out`), each with its arm and
    time when ``locate`` is given (``locate(mask)``: where the first ``True`` cell lies).
    """
    if state_type not in ("auto", "numeric", "categorical"):
        raise ValueError(
            f"state_type must be 'auto', 'numeric' or 'categorical'; got {state_type!r}"
        )
    values = np.asarray(values)
    missing = is_missing(values)
    if values.dtype.kind == "b":
        values = values.astype(float)
    if state_type != "categorical" and values.dtype.kind in "iuf":
        out = values.astype(float)
        if np.isinf(out).any():
            raise ValueError(f"{name} contains infinite values")
        return out, None
    obj = values.astype(object)
    present = obj[~missing]
    if state_type != "categorical":
        parsed = pd.to_numeric(pd.Series(present, dtype=object), errors="coerce").to_numpy(float)
        ok = ~np.isnan(parsed)
        if ok.all():
            out = np.full(values.shape, np.nan)
            out[~missing] = parsed
            return out, None
        if state_type == "numeric" or ok.any():
            kind = "must be numeric" if state_type == "numeric" else "mixes numbers and text"
            raise ValueError(f"{name} {kind}: "
                             + odd_ones_out(present, ok, np.flatnonzero(~missing.ravel()),
                                            values.shape, locate,
                                            numeric=state_type == "numeric"))
    try:
        labels = tuple(sorted(set(present.tolist())))
    except TypeError:
        labels = tuple(sorted(set(present.tolist()), key=str))
    lookup = {lab: i for i, lab in enumerate(labels)}
    codes = np.array([lookup[v] for v in present], dtype=np.int64)
    rare = rare_labels(labels, codes, np.flatnonzero(~missing.ravel()), values.shape, locate)
    if rare:
        warnings.warn(f"{name}: {rare}", RareLabelWarning, stacklevel=3)
    out = np.full(values.shape, np.nan)
    out[~missing] = codes
    return out, labels


def _is_word(label: Any) -> bool:
    """Text that does not read as a number: a label to misspell, not a code ('5', 2.0)."""
    if not isinstance(label, str):
        return False
    try:
        float(label)
    except ValueError:
        return True
    return False


def rare_labels(labels: Sequence[Any], codes: np.ndarray, positions: np.ndarray,
                shape: tuple[int, ...], locate: Locate | None = None,
                most: int = 3) -> str | None:
    """The categorical states seen so rarely beside common ones that they may be misspelt.

    A label is rare when seen at most ``RARE_LABEL_COUNT`` (3) times and in under
    ``RARE_LABEL_SHARE`` (0.5 %) of the observed states; rare words are named only when some
    label is not rare (numbers, also written as text, are codes, not words to misspell). A
    close common label (``difflib.get_close_matches``) is named as the one perhaps
    meant.

    Parameters
    ----------
    labels : sequence
        The distinct labels.
    codes : numpy.ndarray of int
        Each observed state's position in ``labels``.
    positions : numpy.ndarray of int
        Where each observed state lies in the flattened column.
    shape : tuple of int
        The column's shape (of the masks given to ``locate``).
    locate : callable, optional
        ``locate(mask)``: the arm and time of the first ``True`` cell of ``mask``.
    most : int, default=3
        Rare labels named; the others are counted.

    Returns
    -------
    str or None
        The message of a :class:`~markovtest.exceptions.RareLabelWarning`, or ``None``.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest.parse import rare_labels
    >>> codes = np.r_[np.zeros(500, int), np.ones(500, int), 2]
    >>> print(rare_labels(["low", "mid", "lwo"], codes, np.arange(1001), (1001,)))
    state 'lwo' is seen 1 time among 1,001 observed states; did you mean 'low'? Every
    distinct label is a state of its own
    """
    seen = np.bincount(codes, minlength=len(labels))
    rare = (seen <= RARE_LABEL_COUNT) & (seen < RARE_LABEL_SHARE * len(codes))
    if rare.all():
        return None
    rare &= np.array([_is_word(lab) for lab in labels], dtype=bool)
    if not rare.any():
        return None
    common = [lab for lab, r in zip(labels, rare, strict=True) if not r and isinstance(lab, str)]
    parts = []
    for k in np.flatnonzero(rare)[:most]:
        label, n = labels[k], int(seen[k])
        where = _where(locate, positions[np.argmax(codes == k)], shape)
        close = difflib.get_close_matches(label, common, n=1) if isinstance(label, str) else []
        guess = f"; did you mean {close[0]!r}?" if close else ""
        parts.append(f"state {show(label)!r} is seen {n} time{'s' if n > 1 else ''} among "
                     f"{len(codes):,} observed states{where}{guess}")
    more = int(rare.sum()) - len(parts)
    if more:
        parts.append(f"{more:,} more state{'s are' if more > 1 else ' is'} as rare")
    end = " Every" if parts[-1].endswith("?") else "; every"
    return "; ".join(parts) + f"{end} distinct label is a state of its own"


def time_grid(tcol: pd.Series, name: str, time_step: Any,
               arms: pd.Series, start: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Step codes of every row and the time grid: integers, or dates with a stated step.

    Integer times span every integer from the smallest to the largest (a skipped week is a
    missing step); dates span every ``time_step`` from the earliest. Anything else (text,
    fractional numbers, booleans, dates off the grid) is an error naming the first bad row
    (``start``: the position of ``tcol``'s first row in the whole table).
    """
    def bad(mask: Any, what: str) -> ValueError:
        row = int(np.flatnonzero(np.asarray(mask))[0])
        return ValueError(f"time column {name!r} must hold {what}; arm "
                          f"{show(arms.iloc[row])!r} has {show(tcol.iloc[row])!r} at "
                          f"{rows_text([start + row])}")

    if pd.api.types.is_bool_dtype(tcol):
        raise bad(np.ones(len(tcol), dtype=bool), "integers or dates")
    if pd.api.types.is_datetime64_any_dtype(tcol):
        dates = pd.DatetimeIndex(tcol)
    elif pd.api.types.is_numeric_dtype(tcol):
        dates = None
    else:
        text = tcol.astype(object)
        numbers = pd.to_numeric(text, errors="coerce")
        is_bool = text.map(lambda v: isinstance(v, (bool, np.bool_))).to_numpy(bool)
        ok = numbers.notna().to_numpy() & ~is_bool
        if ok.all():
            tcol, dates = numbers, None
        elif ok.any():
            raise bad(~ok, "integers (or dates) only")
        else:
            parsed = pd.to_datetime(text, errors="coerce", format="ISO8601")
            if parsed.isna().all():
                raise bad(parsed.isna(), "integers or dates")
            if parsed.isna().any():
                raise bad(parsed.isna(), "dates only (ISO format, e.g. 2024-01-31)")
            dates = pd.DatetimeIndex(parsed)
    if dates is None:
        if time_step is not None:
            raise ValueError(f"time_step is for dates; time column {name!r} holds integers "
                             "(each integer is one step)")
        tv = tcol.to_numpy(dtype=float)
        frac = ~np.isfinite(tv) | (tv != np.round(tv))
        if frac.any():
            raise bad(frac, "whole numbers (integer steps)")
        lo, hi = int(tv.min()), int(tv.max())
        return (tv - lo).astype(np.int64), np.arange(lo, hi + 1)
    if time_step is None:
        raise ValueError(f"time column {name!r} holds dates; {ADVICE['time_step']}")
    try:
        offset = pd.tseries.frequencies.to_offset(time_step)
    except (ValueError, TypeError):
        raise ValueError(f"time_step {time_step!r} is not a pandas frequency (e.g. '1D', "
                         "'7D', 'W-MON', 'MS')") from None
    lo, hi = dates.min(), dates.max()
    grid = pd.date_range(lo, hi, freq=offset)
    if len(grid) == 0 or grid[0] != lo:
        raise ValueError(f"time column {name!r}: the first time {str(lo)!r} is not on the "
                         f"{time_step!r} grid (e.g. an anchored weekly step on another day)")
    codes = grid.get_indexer(dates)
    if (codes < 0).any():
        raise bad(codes < 0, f"dates every {time_step!r} from {str(lo)!r}")
    return codes.astype(np.int64), np.asarray(grid)


def check_frame(df: Any, arm: str, time: str, state: str, action: str | None,
                features: Sequence[str] | None) -> None:
    """Refuse a long frame without the named columns, rows, arm or time, or with repeats."""
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"df must be a pandas DataFrame; got {type(df).__name__}")
    wanted = [arm, time, state] + ([action] if action else []) + list(features or [])
    missing_cols = [c for c in wanted if c not in df.columns]
    if missing_cols:
        raise ValueError(
            f"column(s) {', '.join(map(repr, missing_cols))} not found; the data has "
            f"columns {', '.join(map(repr, map(str, df.columns)))}"
        )
    if len(df) == 0:
        raise ValueError("the data are empty: no rows")
    check_keys(df, (arm, time))
    dup = df.duplicated([arm, time], keep=False).to_numpy()
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        a, t = df[arm].iloc[i], df[time].iloc[i]
        raise ValueError(duplicate_message(
            arm, time, a, t, np.flatnonzero(((df[arm] == a) & (df[time] == t)).to_numpy())))


def static_features(df: pd.DataFrame, features: Sequence[str], arm_codes: np.ndarray,
                    arm_ids: Any, arm: str) -> pd.DataFrame:
    """One row of ``features`` per arm (indexed by ``arm``); each must be constant within it."""
    grouped = df[list(features)].groupby(arm_codes, sort=True)
    n_values = grouped.nunique(dropna=False)    # one row per arm code, in order
    bad = [c for c in features if n_values[c].max() > 1]
    if bad:
        g = int(np.flatnonzero(n_values[bad[0]].to_numpy() > 1)[0])
        first, second = pd.unique(df[bad[0]].to_numpy()[arm_codes == g])[:2]
        raise ValueError(
            f"feature column {bad[0]!r} varies within arm {show(arm_ids[g])!r} "
            f"({show(first)!r} and {show(second)!r}); features must be static "
            "per arm"
        )
    feats = grouped.first()
    feats.index = pd.Index(arm_ids, name=arm)
    return feats


def nested_rows(data: Any, name: str) -> list[list[Any]]:
    """The rows of a sequence, a list of sequences or a 1-D/2-D array, one list per arm.

    Examples
    --------
    >>> from markovtest.parse import nested_rows
    >>> nested_rows([0, 1, 1], "data"), nested_rows([[0, 1], [1]], "data")
    ([[0, 1, 1]], [[0, 1], [1]])
    """
    if isinstance(data, (str, bytes)):
        raise TypeError(f"{name} must be a sequence of symbols, not a single string")
    if isinstance(data, pd.Series):
        data = data.to_numpy()
    if isinstance(data, np.ndarray):
        if data.ndim == 1:
            return [data.tolist()]
        if data.ndim == 2:
            return [list(r) for r in data.tolist()]
        raise ValueError(f"{name} must be 1-D or 2-D; got {data.ndim} dimensions")
    try:
        items = list(data)
    except TypeError:
        raise TypeError(
            f"{name} must be a Panel, a sequence, a list of sequences or a 2-D array; got "
            f"{type(data).__name__}"
        ) from None
    if len(items) == 0:
        raise ValueError(f"{name} are empty: no observations")
    nested = [not isinstance(x, (str, bytes)) and np.ndim(x) == 1 for x in items]
    if all(nested):
        return [list(x.tolist() if isinstance(x, (np.ndarray, pd.Series)) else x) for x in items]
    if any(nested):
        raise ValueError(f"{name} mixes sequences and single symbols")
    return [items]
