"""Fig. 1 of the seed: a demon learns the time to stop on wood, then adapts when suspended.

    python -m experiments.fig1 [--help]        # the run: data/fig1/
    python -m experiments.fig1.plot [--help]   # its figure: figures/fig1_stopping_time.*

The robot follows the seed's learned task behaviour (ε-greedy Q-learning rewarded for following
the 5 s / 5 s desired mode, :class:`horde.robot.behaviours.TaskQLearning`); one GQ(λ) demon
per robot
answers q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0}, π = STOP⟩ over the seed's 32 features, with ρ
from the behaviour's exact probabilities and θ = 0 at the start. The run is wood, then
suspended, for ``n_seeds`` robots at once (:func:`experiments.common.stream.run_stream`);
every other surface of the wheel model is run alone for the table.

Convergence criterion (stated and checked: a phase that does not meet it is reported in one
line as soon as it has run, and the run still writes what it measured)
    Split a phase into consecutive windows of ``window_steps`` steps and average the seed-mean
    prediction Q((level 7, STOP), STOP) over each. The demon has converged at the end of the
    first window from which on every window mean differs from the one before by at most
    ``tolerance`` (relative); that is never later than the start of the phase's last window.
    The converged prediction is each robot's mean over the phase's last window, and the
    empirical truth below is measured over the same window's visits, so both cover the same
    steps.

The empirical truths (the simulator's own measurement, no learning)
    * ``empirical_steps``: what the plotted state stands for. At every step of the phase's last
      window at which the robot was in (level 7, STOP) and took STOP — every step that updates
      Q((7, STOP), STOP) — the wheel's recorded physical state (speed, current, encoder phase)
      is restored in the simulator and STOP is held until the reading is 0
      (:func:`horde.robot.truth.empirical_stopping_steps`). Their mean per robot is the every-visit
      Monte-Carlo target of a λ = 1 demon.
    * ``full_speed_steps``: the clean number, STOP from the steady ROTATE speed.
    The two differ because level 7 aliases every reading ≥ 600 ticks per step: the wheel is
    still in level 7 for a while after STOP, so later visits have fewer steps left.

The 95% band and intervals are Student-t intervals over the robots,
mean ± t_{0.975, n−1} · s / √n (:func:`experiments.common.stats.t_half_width`).

Outputs (``out_dir``, default ``data/fig1``): ``predictions.csv`` (tidy: step, time, surface,
robot, predicted steps of the plotted state, every ``record_every`` steps), ``values.csv``
(every state's Q(s, STOP) for every robot every ``snapshot_every`` steps), ``truths.csv`` (per
surface and robot), ``log_robot0.csv.gz`` (robot 0's whole stream, every step, in the log
format of :mod:`horde.logs` plus ρ, δ, curiosity, task reward and the plotted prediction),
``values_robot0.csv.gz`` (robot 0's Q(s, STOP) for all 16 states at every step, the same rows
as the log, ``%.5g``), ``metadata.json`` and ``results.json`` (key ``fig1``, merged into
``data/results.json``).

Modules: ``run`` (:class:`Fig1Settings`, the convergence criterion, the truths at the visits,
the runs and the files), ``tables`` (the report's tables, from results.json alone), ``plot``
(the figure, from the data files alone).
"""
