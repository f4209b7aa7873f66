"""Many questions in parallel on a real robot: nexting over the Critterbot log.

The seed paper ends by promising that "an off-policy demon framework allows many such
questions to be answered in parallel". This experiment does that on real data: a horde of
D = (number of sensors) × (number of timescales) demons, all learning at once from the real
Critterbot log in ``data/raw/critterbot/`` (100 Hz, every sensor), one pass, online.

Demon (j, γ) answers q = ⟨r = x_j(t+1), z = 0, γ, π = b⟩: the discounted sum of sensor j's
next readings, G_t = Σ_k γ^k x_j(t+k+1), under the robot's own behaviour (π = b, so ρ = 1 and
φ̄_{t+1} = φ(s_{t+1})). This is "nexting" (Modayil, White & Sutton 2014). Because π = b, the
ideal answer can be computed offline from the log itself, backwards:
G_t = x_j(t+1) + γ G_{t+1}; the error of every demon at every step is then exact.

Features: each sensor is scaled to [0, 1] by its range over the log, then coded by two
tilings of 8 bins each (the second offset by half a bin) plus a bias: binary sparse features
with one active index per tiling per sensor. All demons share them, so one fused
:class:`horde.learners.gq.GQLambda` update per step serves the whole horde.

The error of demon d over a window of steps is its RMSE against the ideal answer divided by
the ideal answer's standard deviation over the whole log (NRMSE), reported for the first
window and for the second half of the log as one window: 1 is what the best constant
prediction achieves over the log, 0 is perfect. The reference each demon must beat is
persistence, "the reading stays as it is": x_j(t) / (1 − γ). Steps near the end of the
log whose ideal answer would need readings past the end (γ^k ≥ 1e-3) are left out of the error.

Run ``python -m experiments.nexting --help``; ``python -m experiments.nexting.plot`` draws
``figures/nexting_critterbot.*`` from ``data/nexting/``. Modules: ``run`` (settings, features,
learning, errors, files), ``tables`` (the report's table), ``plot`` (the figure).
"""
