"""The soak (issue 13, item 5): a long run must stay finite and keep its memory flat.

    python -m experiments.soak [--help]        (make soak)

Two runs, one after the other: ``fig1_stream``, the Fig. 1 stream of one robot (wood, then
suspended; the learned task behaviour and the time-to-stop demon, Fig. 1's settings) for
``stream_steps`` (10⁷), and ``horde``, a :class:`horde.Horde` of ``horde_questions`` (1000)
demons over the seed's 32 features for ``horde_steps`` (10⁶). θ must stay finite, and the
resident memory (``VmRSS``), sampled every ``memory.sample_every`` steps, must grow by at most
``memory.max_growth_bytes`` from its value after ``memory.warmup_steps``. Results go to
``data/soak/soak_results.json`` and ``paper/soak.md``.

Both runs learn with ``learner`` (issue 19): ``retrace`` (gradient Retrace, the default),
``tree_backup`` (GTB(λ)) or ``gq`` (GQ(λ)), see :mod:`horde.learners.bounded`. The table sets
``beside`` (GQ(λ)'s own soak, ``data/soak/soak_results_gq.json``) next to this run, and gives
for each the horde's demons whose |θ| ends past twice their bound (max |cumulant| / (1 − γ))
and the stream's largest sampled |θ| against twice its largest true answer.

Every ``checkpoint_every`` steps a run saves its state to ``soak_checkpoint_<run>.npz``
(:mod:`horde.checkpoint`); a rerun of the same settings after a kill resumes from it and writes
the results an uninterrupted soak would, but for what is measured of the machine
(:data:`MEASURED_KEYS`). Memory is judged per *segment*, the steps one process ran, each after
its own warm-up; each process saves once before its memory at start is read (the first save
makes the archive's buffers).
"""

from experiments.soak.monitor import MEASURED_KEYS, Monitor, resident_bytes
from experiments.soak.run import (
    answer_bounds,
    checkpoint_path,
    horde_questions,
    main,
    render_table,
)
from experiments.soak.settings import RESULTS_NAME, MemoryCheckSettings, SoakSettings

__all__ = [
    "MEASURED_KEYS",
    "RESULTS_NAME",
    "MemoryCheckSettings",
    "Monitor",
    "SoakSettings",
    "answer_bounds",
    "checkpoint_path",
    "horde_questions",
    "main",
    "render_table",
    "resident_bytes",
]
