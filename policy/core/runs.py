"""Independent runs: in this process or in parallel ones, with a progress bar."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["run_jobs"]


def run_jobs(fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]], *, n_jobs: int = 1,
             progress: bool = False, desc: str = "runs", unit: str = "run") -> list[Any]:
    """``[fn(*job) for job in jobs]``, in ``n_jobs`` processes (joblib) when more than one.

    Every job must carry its own seed: the results do not depend on ``n_jobs``.

    Examples
    --------
    >>> from policy.core.runs import run_jobs
    >>> run_jobs(pow, [(2, 3), (3, 2)])
    [8, 9]
    """
    iterator: Any = jobs
    if progress:
        from tqdm import tqdm

        iterator = tqdm(jobs, desc=desc, unit=unit)
    if n_jobs == 1:
        return [fn(*job) for job in iterator]
    from joblib import Parallel, delayed

    return list(Parallel(n_jobs=n_jobs)(delayed(fn)(*job) for job in iterator))
