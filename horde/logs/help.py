"""The help text of each option of the replay's command line (:mod:`horde.logs.replay`)."""

HELP = {
    "log": "the log: a CSV or CSV.gz file in the format of horde.logs.format",
    "alpha": "GQ(λ) step size α, or auto: the Fig. 1 step size 0.005 unless the log's largest "
    "accumulating trace E calls for less, min(0.005, 1/E), so that no update overshoots "
    "(printed; horde.logs.stepsize)",
    "trace": "what GQ(λ)'s trace decays by on each step: retrace = λ·min(1, ρ), which for the "
    "always-STOP target is λ·1{a = STOP} whatever b is (Retrace, Munos et al. 2016: b is not "
    "needed); importance = λ·ρ, ρ = π/b with b from --probabilities (GQ(λ) as in the seed; "
    "grows over a STOP run when b < 1)",
    "eta": "GQ(λ) ratio η of w's step size to α (irrelevant at λ = 1)",
    "lam": "GQ(λ) trace decay λ (1: a Monte-Carlo average, no bootstrapping through aliased "
    "states)",
    "probabilities": "where b(a|s) comes from: log = the log's column; estimate = the log's "
    "counts of (s, a); estimate_given_previous = counts of (s, previous action, a), for "
    "behaviours that hold a command; auto = log if every row has one, else estimate",
    "velocity_scale": "encoder counts per second per unit of the log's velocity column: the "
    "level edges are 1000, 2000, ..., 6000 counts/s divided by it",
    "level_edges": "the 6 level edges E1,...,E6 in the log's own unit, instead of "
    "--velocity-scale: level k in 1..6 is |velocity| from E(k-1) (or above --stopped-below) "
    "to below Ek, level 7 at or above E6",
    "stopped_below": "|velocity| at or below this (in the log's unit) reads as standing still",
    "wheel": "the wheel replayed from a Critterbot log (.crtrlog or .crtrlog.gz, read by "
    "horde.logs.critterbot: velocity = MotorSpeed x 400 counts/s, ROTATE iff MotorCommand is "
    "not 0); other logs have one wheel",
    "level": "the velocity level of the state reported: 0 = standing still, 1..6 between "
    "the level edges, 7 = at or above the top edge (6000 counts/s by default: the wheel at "
    "full speed)",
    "mode": "the desired mode of the state reported (0: STOP, 1: ROTATE)",
    "window": "steps at the end of each stretch over which the prediction is averaged and its "
    "change measured (at most half the stretch)",
    "tolerance": "converged when the last two windows' mean predictions differ by less than "
    "this fraction",
    "agreement": "a stretch agrees when its prediction is within this fraction of the stopping "
    "time measured in its last half (|predicted − measured| ≤ agreement × measured), and the "
    "prediction stays inside what the log can produce",
    "min_visits": "warn when a stretch has fewer STOP steps than this in the reported state",
    "output": "the JSON summary to write; {log} stands for the log's name without .csv/.gz "
    "(a Critterbot log's: with -wheelN); a "
    "relative path is under the current directory",
    "plot": "also draw the prediction over time against the log's measured stopping times: a "
    "PNG beside the JSON, drawn from a CSV of the trace written there too (needs matplotlib: "
    "pip install 'horde[plot]')",
}
"""the help of each setting's option"""
