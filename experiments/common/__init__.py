"""What every experiment shares: settings, the one stream loop, statistics and file output.

* :mod:`experiments.common.settings`: :class:`DemonSettings` (the demon's GQ(λ) defaults, the
  same for every experiment), :class:`WheelSettings` (the simulated wheel),
  :class:`TaskSettings` (the 5 s / 5 s square wave of the desired mode), :class:`Phase`, and
  the settings groups the Fig. 1 family builds on (:class:`RobotsSettings`,
  :class:`StepSizeSettings`, :class:`OffPolicySettings`, :class:`TaskPhasesSettings`,
  :class:`Fig1RunSettings`), each checking its own fields.
* :mod:`experiments.common.stream`: :func:`run_stream`, the robot-behaviour-demon loop, with
  hooks for custom demon features, learners, extra curiosity, divergence and per-step
  observers; :class:`StreamRecorder` keeps every step.
* :mod:`experiments.common.convergence`: Fig. 1's window criterion (:func:`converged_at`) and
  the per-robot band criterion.
* :mod:`experiments.common.stats`: t-intervals, median CIs, Holm, log-rank, Mann-Whitney.
* :mod:`experiments.common.files`: deterministic CSV/gzip writing and
  :func:`write_run_outputs` (tables, metadata, then results.json last).
* :mod:`experiments.common.checks`: the shared argument checks of settings classes.
* :mod:`experiments.common.cli`: the tyro command line with one-paragraph help.

The report's table registry is :mod:`experiments.tables`, its column declarations
:mod:`experiments.table_columns`, and the figures' shared skeleton :mod:`experiments.plotting`.
"""

from experiments.common import cli as _cli  # noqa: F401  (one-paragraph help text in tyro)
