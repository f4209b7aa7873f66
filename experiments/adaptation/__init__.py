"""Adapting after the world changes (issue 11): Fig. 1's run (wood, then suspended, from θ = 0)
for GQ(λ), true online GQ(λ) and Autostep, each at its best α chosen on another seed, all on
the same robots' streams (:mod:`.panel`); ``python -m experiments.adaptation --help``."""
