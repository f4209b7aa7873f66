"""Why a bounded-trace demon drifts on the seed's 16 states (issue 19).

    python -m experiments.aliasing [--help]        (make aliasing)

The soak's Fig. 1 stream with gradient Retrace climbs slowly to a largest |θ| past twice the
largest true answer, where GQ(λ)'s ρ-weighted trace blows up. This study shows that the climb
is convergence, to the wrong place: it runs the soak's Fig. 1 stream (one robot, the learned
task behaviour, ε = 0.01; half on wood, then half suspended) and computes, from the stream's
own transitions, the fixed point the bounded-trace demon converges to, exactly
(:func:`~experiments.aliasing.run.cut_trace_fixed_point`), against the truth the simulator
measures. See :mod:`experiments.aliasing.run`.
"""
