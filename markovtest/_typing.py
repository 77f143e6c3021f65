"""Literal aliases for every string option of :mod:`markovtest`."""

from typing import Literal

#: How the action enters the context of an order-h chain.
ActionContext = Literal["auto", "none", "current", "history"]
#: Parameter-counting convention (see :func:`markovtest.select_order`).
Parameters = Literal["full", "observed", "nonzero"]
#: Test statistic of :func:`markovtest.markov_test`.
TestMethod = Literal["auto", "g2", "pearson", "conditional", "bootstrap"]
#: Method of :func:`markovtest.stationarity_test`.
StationarityMethod = Literal["auto", "g2", "pearson", "conditional"]
#: Method of :func:`markovtest.gof_test`.
FitMethod = Literal["auto", "g2", "pearson", "montecarlo"]
#: How select_order's test criterion sets its level from ``level`` and the sample size.
LevelRule = Literal["fixed", "sqrt_n"]
CVRule = Literal["1se", "max"]
#: Statistic simulated by the bootstrap.
BootstrapStatistic = Literal["g2", "pearson"]
#: How the state column is interpreted by :meth:`markovtest.Panel.from_frame`.
StateType = Literal["auto", "numeric", "categorical"]
