"""Curiosity study (issue 5): does a learning-progress reward find faster-converging behaviour?

Every behaviour drives a batch of robots (one per seed) through wood, then suspended; each
robot's time-to-stop demon (the seed's q = ⟨r=1, z=0, γ=1{reading≠0}, π=STOP⟩, the same GQ(λ)
settings for every behaviour) learns off-policy from it. A robot is judged against its own
visit-weighted physical truth: truth(s) is the mean, over every step of the phase at which it
took STOP in state s, of the true steps to a zero reading from the wheel's logged physical
state with STOP held (what an unbiased estimator over the same features and data converges
to; it removes the aliasing bias of the 16 states that no behaviour can escape). Measures per
robot and phase: ``fig1_state``, the relative error of Q(s*, STOP) at s* = (level 7, STOP);
``all_states``, the largest over the states the dynamics reach (a never STOP-visited one counts
as infinite). The convergence step is the first from which the error stays ≤ ``band`` to the
phase's end, for at least ``min_hold_steps``; otherwise the robot is censored, as is a demon
whose |θ| exceeds ``divergence_bound`` (its weights are then reset).

``settings`` (the behaviours and settings), ``run`` (one run; the sweep and its command line),
``analysis`` (tidy tables, summaries, tests and verdicts), ``tables`` (the report's), ``plot``.
Outputs in ``data/curiosity/``: ``runs/<behaviour>-<condition>.json`` (one per run, from
:func:`horde.sweep.run_sweep`), ``per_seed.csv`` and ``error_curves.csv`` (tidy),
``results.json`` (``curiosity``: per run the after-the-change numbers with ``from_scratch``
inside; ``curiosity_study``: tests, Holm family, verdicts, settings) and ``metadata.json``.
"""
