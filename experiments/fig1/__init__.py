"""Fig. 1 of the seed: a GQ(λ) demon learns the time to stop, q = ⟨r = 1, z = 0,
γ = 1{v_wheel ≠ 0}, π = STOP⟩ from (level 7, STOP), on wood and then suspended, against the
simulator's stopping times at the same visits (``python -m experiments.fig1 --help``; the
figure: ``python -m experiments.fig1.plot``). The report, paper/sections/10_fig1.md.j2, states
the convergence criterion, the truths and the intervals.
"""
