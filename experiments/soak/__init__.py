"""The soak (issue 13, item 5): a long run must stay finite and keep its memory flat.

    python -m experiments.soak [--help]        (make soak)

Two runs, one after the other, in this process:

``fig1_stream``
    The Fig. 1 stream for ``stream_steps`` control steps (10⁷ by default; one robot, not a
    batch: 10⁷ steps of one stream): the simulated wheel (:class:`horde.robot.wheel.WheelBatch` of
    one), on wood for the first half and suspended for the second, driven by the seed's learned
    square-wave task behaviour (:class:`horde.robot.behaviours.TaskQLearning`, Fig. 1's ε and step
    size), and the time-to-stop demon (:class:`horde.robot.stopping.StoppingDemons`, Fig. 1's α, η,
    λ) learning from it, with ρ from the behaviour's exact probabilities.
``horde``
    A horde of ``horde_questions`` demons (1000 by default) for ``horde_steps`` steps (10⁶)
    of the same kind of stream, through :class:`horde.horde.Horde` over the seed's 32
    features: a tenth predict the next velocity level (nexting, a cumulant function), the rest
    constant-cumulant questions; target policies STOP, ROTATE and uniform; γ from 0 to 0.95.

For each run: no exception and no NaN (θ is checked at every sample), and the resident memory
(``VmRSS`` of ``/proc/self/status``) sampled every ``memory.sample_every`` steps; the memory
"at start" is taken after ``memory.warmup_steps``, when every lazily made buffer and compiled kernel
exists, and the growth from it to the end and to the largest sample must stay within
``memory.max_growth_bytes`` (1 MB). The results, with the settings and git commit, go to
``data/soak/soak_results.json``, and a table of them to ``paper/soak.md``.

Stopping and going on
    Every ``checkpoint_every`` steps (500 000 by default, a few minutes of work) a run saves
    its state to ``data/soak/soak_checkpoint_<run>.npz`` (:mod:`horde.checkpoint`, kind
    ``"soak fig1_stream"`` or ``"soak horde"``, valid for these settings but ``out_dir``,
    ``table`` and ``checkpoint_every``): the wheel (physical state, noise generator), the task
    behaviour's Q, the demons' learner (θ, w, e, ...), the action generator, the level the next
    step starts from, the next step, and the monitor's samples so far. A finished run leaves
    its result there, so an interruption of the horde run does not redo the stream. Rerunning
    ``make soak`` (the same settings) after a kill resumes from them and writes the results an
    uninterrupted soak would, but for what is measured of the machine
    (:data:`MEASURED_KEYS`: wall times and memory); a soak that ends deletes its checkpoints.
    A checkpoint of other settings is a ``ValueError`` naming the file and the setting.

Memory across a resume
    A resumed process starts from its own baseline: comparing its memory with the killed
    process's would say nothing about a leak. So memory is judged per *segment*, the steps one
    process ran: each segment has its own warm-up (``memory.warmup_steps`` after it began), start,
    end and peak (``segments`` in the results), and a run is flat when every segment long
    enough to be judged is, and at least one is. The table shows the segment that grew most,
    and says how many processes a run took. Saving a checkpoint happens inside the measured
    loop, so its memory is part of what is judged; but each process saves once when it begins,
    before its memory at start is read, since the first save makes the archive's buffers (once,
    about 1.5 MB in the full soak, flat over every later save), as warm-up makes the kernels.
"""

from experiments.soak.monitor import MEASURED_KEYS, Monitor, resident_bytes
from experiments.soak.run import (
    answer_bounds,
    checkpoint_path,
    horde_questions,
    main,
    run_fig1_stream,
    run_horde,
)
from experiments.soak.settings import RESULTS_NAME, TABLE_PATH, MemoryCheckSettings, SoakSettings
from experiments.soak.table import render_table

__all__ = [
    "MEASURED_KEYS",
    "RESULTS_NAME",
    "TABLE_PATH",
    "MemoryCheckSettings",
    "Monitor",
    "SoakSettings",
    "answer_bounds",
    "checkpoint_path",
    "horde_questions",
    "main",
    "render_table",
    "resident_bytes",
    "run_fig1_stream",
    "run_horde",
]
