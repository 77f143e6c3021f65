"""Reports: the one Markdown table writer of the policy reports."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

__all__ = ["markdown_table"]


def markdown_table(df: pd.DataFrame, decimals: int = 1) -> str:
    """A DataFrame as a GitHub Markdown table (numbers to ``decimals``, blanks for NaN).

    Examples
    --------
    >>> import pandas as pd
    >>> from policy.core.report import markdown_table
    >>> print(markdown_table(pd.DataFrame({"mean": [44.25, None]}, index=["Whittle", "x"])))
    |  | mean |
    |---|---|
    | Whittle | 44.2 |
    | x |  |
    """
    def cell(v: Any) -> str:
        if isinstance(v, float | np.floating):
            return "" if pd.isna(v) else f"{v:.{decimals}f}"
        return str(v)

    head = "| " + str(df.index.name or "") + " | " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "---|" * (len(df.columns) + 1)
    body = ["| " + str(i) + " | " + " | ".join(cell(v) for v in row) + " |"
            for i, row in zip(df.index, df.itertuples(index=False), strict=True)]
    return "\n".join([head, rule, *body])
