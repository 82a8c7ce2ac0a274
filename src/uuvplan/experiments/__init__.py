"""The paper's experiments (Table I, Table II, Monte Carlo, Fig. 12) as resumable runs."""
