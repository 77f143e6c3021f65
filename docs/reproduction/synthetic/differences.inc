(Written for the run in this folder: 10 runs, seed 0; the whole command, N = 90 with every
baseline and the N and k tables, took 1,467 s with ``--n-jobs 2`` on this two-core
machine; the N = 90 results are identical with one process.)

* **TARI is ahead of every baseline but the myopic one, by less than in the paper.** TARI
  keeps 53.0 % of the non-random arms engaged on average, against 45.8 % for round-robin
  (+16 %, paper +102.5 %) and 37.4 % for random (+42 %, paper +128.6 %). The one-step
  myopic policy, not in the paper, does slightly better than TARI (54.8 %, TARI -3.4 %,
  interval -5.5 to -1.3 %): with motivation-based agents, whose state a call resets to
  baseline, the immediate gain already says most of what a call is worth.
* **The binary Whittle baseline is far weaker than in the paper (TARI +165 %, paper
  +44 %).** Its two states lump a habit former at 0, which a call cannot revive (a call
  multiplies the state), with one just below 0.25. In the training population (slow drops)
  calls do lift habit formers out of the low state (the estimated chance is about 0.14), so
  the index ranks low-state habit formers first; in the test population (drops three times
  faster) most of them sit at 0, and the calls are wasted. With 5 bins the Whittle policy
  separates them and comes within 5 % of TARI (interval -3 % to +13 %), as an independent
  run noted in the design notes; 9 bins (+20 %) and history (+23 to +27 %) are in between.
  The paper's Whittle variants got *worse* with more bins and history; ours get better,
  and we believe the paper's binary baseline was better than ours for a reason its text
  does not give (its clustering, its estimation, or its reading of the generator).
* **Readings of the generator**: ``±`` as symmetric noise, additive drops, states clipped
  to [0, 1], the noisy feature as the type index plus Gaussian noise (sd 0.5), the first
  decision at the agents' initial states with the history window padded by that state
  (:mod:`policy.synthetic`, :func:`policy.simulate`). Each is a parameter.
* **Forecaster**: TARI here uses the kNN forecaster (:doc:`/user_guide/forecasting`), not
  the paper's LSTM; it misjudges what a call does to a habit former at 0 (see
  :doc:`/user_guide/scheduling`), which costs TARI calls.
* **The statistics**: the paper does not define its mean and max; ours are the relative
  difference of time-averaged engagement per run (mean over runs, 95 % interval) and the
  largest relative difference of the run-averaged curves (which explodes when the other
  policy's engagement approaches 0, as for control).
* **Varying N and k**: against the binary Whittle baseline TARI gains about as much at every
  N (+165 to +176 %, k = 0.1 N), far more than the paper's +44 to +48 %, for the reason
  above. Varying k at N = 90 the gain is +41 % with a single call a step (paper +38 %), and
  smaller with k = 18 (+26 %, paper +89 %); probably because with 18 calls a step (for 30
  habit formers) the Whittle policy has calls left over for the motivation-based agents
  after wasting some on habit formers at 0. We have not checked this further.
