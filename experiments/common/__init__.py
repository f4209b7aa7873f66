"""What every experiment shares: settings pieces, the one stream loop, statistics and files.

* :mod:`experiments.common.settings`: :class:`DemonSettings`, :class:`WheelSettings`,
  :class:`TaskSettings`, :class:`Phase` and the checks of settings fields;
* :mod:`experiments.common.stream`: :func:`run_stream`, the robot-behaviour-demon loop, with
  the hooks of :mod:`experiments.common.stream_hooks`;
* :mod:`experiments.common.convergence`: Fig. 1's window criterion and the per-robot band;
* :mod:`experiments.common.stats`: t-intervals, median CIs, Holm, log-rank, Mann-Whitney;
* :mod:`experiments.common.files`: deterministic CSV/gzip writing and
  :func:`~experiments.common.files.write_run_outputs` (results.json last);
* :mod:`experiments.common.cli`: the tyro command line.
"""
