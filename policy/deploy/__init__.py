"""policy.deploy: the weekly call list of a programme.

Fitting a forecaster on a programme's files with their columns and scale, the call list
with the reason for every skipped arm, reading large files block by block, and the Dask
engine. Imports ``policy.core`` and the packages below only.
"""

from .calls import CallList, TopCalls, rank_arms, score_arms, select_calls
from .deployment import (
    Columns,
    Deployment,
    fit_deployment,
    load_deployment,
    read_panel,
    save_deployment,
    select_deployment,
)

__all__ = [
    "CallList",
    "Columns",
    "Deployment",
    "TopCalls",
    "fit_deployment",
    "load_deployment",
    "rank_arms",
    "read_panel",
    "save_deployment",
    "score_arms",
    "select_calls",
    "select_deployment",
]
