(Written for the run in this folder: 10 runs, seed 0, ``--n-jobs 2``. The whole command,
N = 90 with every policy plus the N and k tables, used 231 s of CPU; it took 1,508 s of
wall time because it ran under ``nice -n 10`` on a two-core machine whose load average
was 12 to 15 at the time. On two idle cores that is about two minutes. Profile of a
2-run run of the same command, by cumulative time: 74 % in the gradient-boosting
forecasts of TARI's rollouts (the compiled tree loop of ``forecast/_tree_kernels.py``,
2.6 times faster than scikit-learn's ``predict`` on a rollout's 180 rows with one thread,
``benchmarks/bench_gbm_predict.py``, and immune to the OpenMP oversubscription that made
scikit-learn's default-threaded ``predict`` take 2.6 s a call on this loaded machine),
13 % fitting the
forecaster (once a run, shared by TARI and myopic and by every cell of the grid), 4 %
the Whittle policies' choices, 3 % imports, 2 % the report and its figure.)

* **TARI is ahead of Whittle (2 bins), round-robin, random and myopic, each interval
  clear of 0, by less than in the paper.** TARI keeps 52.1 % of the non-random arms
  engaged on average; the binary Whittle policy 44.0 % (TARI +19.4 %, interval +15.8 to
  +23.1; paper +44.2 %), round-robin 35.8 % (+47.3 %, +43.2 to +51.5; paper +102.5 %),
  random 26.5 % (+97.0 %, +88.0 to +106.0; paper +128.6 %). The myopic policy, not in the
  paper, is close (49.8 %, TARI +4.7 %, +2.4 to +7.1). The order of the paper holds:
  TARI, then the binary Whittle policy, then round-robin, then random.
* **Against control the text's metric has no interval.** Control engages 24 % of the arms
  after the first step and nobody after the seventh (all arms drop), so the per-step
  relative difference exists for 7 steps only and is huge (+5,418 %), and leaving one run
  out changes which steps count: the jackknife interval (-2,577 to +13,412 %) includes 0.
  The paper leaves control out of its table for this reason. The other readings do give
  an interval: per run, time-averaged, +4,150 % (+3,408 to +4,892); per (run, step) cell,
  +861 % (+642 to +1,080).
* **TARI is within 2 % of Algorithm 1 run on the true simulator.** TARI-oracle keeps
  53.1 % engaged (TARI -1.8 %, interval -3.9 to +0.4): the learned forecaster costs
  little. It also bounds what any forecaster can give Algorithm 1 here, and shows that
  the myopic policy's gap to TARI (4.7 %) is most of what looking ahead is worth with
  these agents: a call resets a motivation-based agent, whatever comes after.
* **TARI leaves random agents alone**: 11.9 of its 468 calls a run (2.5 %) go to random
  agents, against a third for round-robin and random. With the kNN forecaster it is
  29 % (the forecaster table), which is why the choice of forecaster matters beyond its
  error; the paper says TARI "never intervenes on Random agents".
* **The finer Whittle variants are as good as TARI or better, where the paper has them
  far behind.** With 5 bins the Whittle policy keeps 53.0 % engaged (TARI -1.7 %, -4.2 to
  +0.9), with 9 bins 56.6 % (TARI -7.9 %, -9.5 to -6.2); with history 45.5 to 48.9 %
  (TARI +7 to +15 %). The paper reports TARI +115 % and +138 % over 5 and 9 bins, more
  than over the binary baseline; in ours more bins help Whittle, as they should when the
  per-type clusters are recovered (99.5 % of the agents) and the habit formers at 0,
  whom no call revives, get a bin of their own. We cannot say what made the paper's
  finer baselines worse. The history variants spend 16 % (h = 3) and 31 % (h = 5) of
  their calls on random agents: 8 and 32 states a cluster leave many contexts with few
  observations.
* **Varying N and k.** Against the binary Whittle policy TARI gains about as much at every
  N (+17 to +19 %, k = 0.1 N; paper +44 to +48 %) and more with more calls (k = 18:
  +34.9 %, paper +88.7 %), as in the paper. With a single call a step (k = 1) TARI *loses*
  (-14.0 %, -27.1 to -0.9; paper +37.8 %). We have not checked why; a likely reason is
  that TARI's ratio u / v favours an arm whose engagement a call lengthens most *relative*
  to never (u = 3, v = 1 beats u = 12, v = 6), which with a single call a step is a poor
  use of it, while the Whittle index values the call in absolute terms.
* **The readings** (each a parameter, toggled in the sensitivity table): ``±`` as
  symmetric noise, additive drops, states clipped to [0, 1], 7 real passive steps before
  the first decision, the per-type feature with noise sd 0.25, a habit held for d steps,
  the per-step metric, gradient boosting on the change, 1,000 training agents.
* **The forecaster**: classical, not the paper's LSTM; it matches or beats the paper's
  best deep models on the paper's own protocol (the forecaster table).
