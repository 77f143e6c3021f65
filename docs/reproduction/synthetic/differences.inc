(Written for the run in this folder: 10 runs, seed 0, ``--n-jobs 2``. On a quiet two-core
machine (load average 1.0) the command, ``tari reproduce synthetic --runs 10 --seed 0``,
takes 176 s of wall time for N = 90 with every policy plus the N and k tables.
Profile of a 2-run run of the same command, by cumulative time: 74 % in the
gradient-boosting forecasts of TARI's rollouts (the compiled tree loop of
``forecast/_tree_kernels.py``, 2.6 times faster than scikit-learn's ``predict`` on a
rollout's 180 rows with one thread, ``benchmarks/bench_gbm_predict.py``), 13 % fitting
the forecaster (once a run, shared by TARI and myopic and by every cell of the grid), 4 %
the Whittle policies' choices, 3 % imports, 2 % the report and its figure.)

* **TARI is ahead of Whittle (2 bins), round-robin, random, myopic and control, each
  interval clear of 0, by less than in the paper.** TARI keeps 52.1 % of the non-random
  arms engaged on average; the binary Whittle policy 44.0 % (TARI +19.4 %, interval
  +15.8 to +23.1; +8.2 points, +6.6 to +9.7; paper +44.2 %), round-robin 35.8 % (+47.3
  %, +43.2 to +51.5; +16.3 points; paper +102.5 %), random 26.5 % (+97.0 %, +88.0 to
  +106.0; +25.6 points; paper +128.6 %). The myopic policy, not in the paper, is close
  (49.8 %, TARI +4.7 %, +2.4 to +7.1; +2.4 points, +1.2 to +3.5). The order of the paper
  holds: TARI, then the binary Whittle policy, then round-robin, then random. The binary
  Whittle policy is itself ahead of round-robin (+25.0 %, +21.3 to +28.6; +8.2 points,
  +7.3 to +9.1) and random (+66.3 %, +58.5 to +74.1; +17.4 points, +16.3 to +18.6):
  ``load_results(folder).improvement("Whittle")`` and ``.difference("Whittle")``.
* **Against control the relative difference has no interval; the absolute one does.**
  Control engages 24 % of the arms at the first step, nobody after the sixth but one arm
  in one run at the seventh. The relative difference exists at 7 steps and is huge there
  (+5,418 %, driven by that one arm: 31,800 % at the seventh step). Leaving that run out
  empties the step, so the jackknife has no interval to give, and we give none. The paper leaves control out of its table for the same reason. In
  percentage points TARI is +50.8 ahead of control (interval +49.2 to +52.5). The other relative readings are defined
  but weigh a handful of arms: per run, time-averaged, +4,150 % (+3,408 to +4,892); per
  (run, step) cell, +861 % (+642 to +1,080).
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
  +0.9), with 9 bins 56.6 % (TARI -7.9 %, -9.5 to -6.2; -4.5 points, -5.5 to -3.4); with
  history 45.5 to 48.9 % (TARI +7 to +15 %). The paper reports TARI +115 % and +138 %
  over 5 and 9 bins, more than over the binary baseline. Measured (section "Two
  departures"): the 9-bin policy is ahead of Algorithm 1 run on the true simulator too
  (3.5 points), and only when calls are to spare (Algorithm 1 is ahead up to k = 3,
  level at k = 5). It spends the spare calls building habits in habit formers, a run of
  calls that TARI's act-once-then-never index cannot value by design. The readings the
  text leaves open (discount 0.99, ``u - v``) do not change the order. The one reading
  that puts TARI far ahead (clusters blind to the type: TARI +95.5 %) is the one the
  text rules out. The history variants spend 16 % (h = 3) and 31 % (h = 5) of their
  calls on random agents: 8 and 32 states a cluster leave many contexts with few
  observations.
* **Varying N and k.** Against the binary Whittle policy TARI gains about as much at every
  N (+17 to +19 %, k = 0.1 N; paper +44 to +48 %) and more with more calls (k = 18:
  +34.9 %, paper +88.7 %), as in the paper. With a single call a step (k = 1) TARI
  *loses* (-14.0 %, -27.1 to -0.9; -1.7 points, -3.4 to -0.1; paper +37.8 %). Measured
  (:doc:`/user_guide/departures`): Algorithm 1 on the true simulator wins there by +33.9 %
  (+30.5 to +37.3), close to the paper's figure, so the loss is our forecaster's. TARI's
  one call a step goes to a random agent 13 % of the time and to a habit former 11 %;
  the oracle's always goes to a motivation-based agent. Ranking by ``u - v`` instead of
  the ratio ``u / v`` does worse, so the ratio is not what loses.
* **The readings** (each a parameter, toggled in the sensitivity table): ``±`` as
  symmetric noise, additive drops, states clipped to [0, 1], 7 real passive steps before
  the first decision, the per-type feature with noise sd 0.25, a habit held for d steps,
  the per-step metric, gradient boosting on the change, 1,000 training agents.
* **The forecaster**: classical, not the paper's LSTM; it matches or beats the paper's
  best deep models on the paper's own protocol (the forecaster table).
