"""Fig. 1 of the seed: a GQ(λ) demon per robot answers q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0},
π = STOP⟩ under the learned task behaviour, wood then suspended, and every other surface alone
(``python -m experiments.fig1 --help``; the figure: ``python -m experiments.fig1.plot``).

Convergence: the seed-mean prediction Q((level 7, STOP), STOP), averaged over windows of
``window_steps``, has converged at the end of the first window from which on every window mean
differs from the one before by at most ``tolerance`` (relative). The converged prediction is
each robot's mean over the phase's last window; its truth (``empirical_steps``) restores the
wheel of every STOP visit to the state in that window and holds STOP until the reading is 0;
``full_speed_steps`` stops from steady full speed. Intervals: Student-t over the robots.
"""
