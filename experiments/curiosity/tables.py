"""The curiosity study's report tables, from data/results.json alone
(``{{ table("curiosity.fig1_state") }}``; see :mod:`experiments.report`)."""

from __future__ import annotations

from typing import Any

import pandas as pd

__all__ = ["all_states", "fig1_state", "headline", "noise", "shown_ci", "tests", "verdict_words"]

#: tables show a convergence interval only over at least this many robots: a t-interval over
#: two (t = 12.7) says nothing useful; results.json holds it from two on
MIN_ROBOTS_FOR_SHOWN_CI = 3

Record = dict[str, Any]


def _ci(ci: list[float] | None) -> str:
    return "—" if ci is None else f"[{ci[0]:.0f}, {ci[1]:.0f}]"


def shown_ci(s: Record) -> list[float] | None:
    """The convergence interval that the tables show (see MIN_ROBOTS_FOR_SHOWN_CI)."""
    ci = s["convergence_steps_ci95"]
    return ci if ci is not None and s["n_converged"] >= MIN_ROBOTS_FOR_SHOWN_CI else None


def _mean_with_ci(s: Record) -> str:
    mean = s["convergence_steps_mean"]
    if mean is None:
        return "—"
    return (
        f"{mean:.0f} (n = {s['n_converged']})"
        if shown_ci(s) is None
        else f"{mean:.0f} {_ci(shown_ci(s))}"
    )


def _convergence(results: Record, measure: str, clean: bool) -> pd.DataFrame:
    """Per behaviour, clean (``clean``) or under a condition (``name@condition``): its summary
    from scratch and after the change."""
    columns = ["behaviour", "from scratch: converged", "mean steps [95% CI]"]
    columns += ["after change: converged", "mean steps [95% CI]", "restricted mean after change"]
    rows = [
        [
            f"`{name}`",
            f"{s['from_scratch']['n_converged']}/{s['from_scratch']['n_seeds']}",
            _mean_with_ci(s["from_scratch"]),
            f"{s['n_converged']}/{s['n_seeds']}",
            _mean_with_ci(s),
            f"{s['restricted_mean_steps']:.0f} {_ci(s['restricted_mean_ci95'])}",
            f"{s['task_reward_mean']:.3f}",
        ]
        for name, entry in results["curiosity"].items()
        if ("@" in name) != clean
        for s in [entry[measure]]
    ]
    return pd.DataFrame(rows, columns=[*columns, "task reward"])


def fig1_state(results: Record) -> pd.DataFrame:
    """Convergence of Q((7, STOP), STOP) per behaviour (clean condition)."""
    return _convergence(results, "fig1_state", clean=True)


def all_states(results: Record) -> pd.DataFrame:
    """Convergence over every reachable state per behaviour (clean condition)."""
    return _convergence(results, "all_states", clean=True)


def noise(results: Record) -> pd.DataFrame:
    """Fig. 1 state convergence under encoder noise and distractor demons."""
    return _convergence(results, "fig1_state", clean=False)


def _tests(results: Record) -> list[Record]:
    """One record per measure and phase: the study's tests, with ``measure`` and ``phase``."""
    return [
        {"measure": measure, "phase": phase, **t}
        for measure, by_phase in results["curiosity_study"]["tests"].items()
        for phase, t in by_phase.items()
    ]


def _best(t: Record, kind: str) -> str:
    """The best behaviour of ``kind`` ("curiosity", "alternation") with its restricted mean."""
    name, mean = t[f"best_{kind}"], t[f"best_{kind}_restricted_mean"]
    label = "all tie" if t["all_tied"] else "tie for best" if name is None else f"`{name}`"
    return f"{label} ({mean:.0f})"


def _p_with_holm(test: Record) -> str:
    if test["p_value"] is None:
        return "—"
    holm = "—" if test["p_holm"] is None else format(test["p_holm"], ".3g")
    return f"{test['p_value']:.3g} [{holm}]"


def verdict_words(t: Record) -> str:
    """A cell's answer to "at least as efficient as the best alternation?", in words."""
    v = t["verdict"]
    if t["all_tied"]:
        return "undecided: every robot censored under every behaviour (all tie)"
    if not v["tested"]:
        return "undecided: no test (a tie for best)"
    if not v["significant"]:
        return f"no significant difference (Holm p = {t['curiosity_vs_alternation']['p_holm']:.2g})"
    return "yes" if v["curiosity_at_least_as_fast"] else "no"


def tests(results: Record) -> pd.DataFrame:
    """Best curiosity behaviour against the best alternation and the square wave."""
    return pd.DataFrame(
        {
            "measure, phase": f"{t['measure']}, {t['phase']}",
            "best curiosity": _best(t, "curiosity"),
            "best alternation": _best(t, "alternation"),
            "log-rank p (vs alt.) [Holm]": _p_with_holm(t["curiosity_vs_alternation"]),
            "log-rank p (vs square wave) [Holm]": _p_with_holm(t["curiosity_vs_square_wave"]),
            "at least as efficient?": verdict_words(t),
        }
        for t in _tests(results)
    )


def _who_converged(summary: Record, t: Record) -> str:
    """The converged robots of the best curiosity and alternation behaviours and the square
    wave, for the test ``t``'s measure and phase."""
    who = []
    for name in (t["best_curiosity"], t["best_alternation"], "square_wave_task"):
        if name is not None:
            s = summary[name][t["measure"]]
            s = s if t["phase"] == "after_change" else s[t["phase"]]
            mean = s["convergence_steps_mean"]
            where = "" if mean is None else f", mean {mean:.0f}"
            who.append(f"`{name}`: {s['n_converged']}/{s['n_seeds']}{where}")
    tied = "every alternation and curiosity robot censored (all tie); " if t["all_tied"] else ""
    return tied + "; ".join(who)


def headline(results: Record) -> pd.DataFrame:
    """Per measure and phase: who converged, the log-rank test and the phase-mean errors."""
    rows = []
    for t in _tests(results):
        alt = t["curiosity_vs_alternation"]
        rows.append(
            {
                "measure, phase": f"{t['measure']}, {t['phase']}".replace("_", " "),
                "converged (robots, mean steps)": _who_converged(results["curiosity"], t),
                "log-rank p, curiosity vs alt. [Holm]": (
                    "—"
                    if alt["p_value"] is None and alt["p_holm"] is None
                    else f"{alt['p_value']:.2g} [{alt['p_holm']:.2g}]"
                ),
                "phase-mean error: best curiosity vs best alternation": (
                    f"{t['best_curiosity_mean_error']:.3f} (`{t['best_curiosity_by_error']}`) vs "
                    f"{t['best_alternation_mean_error']:.3f} (`{t['best_alternation_by_error']}`)"
                ),
                "Mann-Whitney p [Holm]": (
                    f"{t['mean_error_mannwhitney_p_vs_alternation']:.2g}"
                    f" [{t['mean_error_holm_p_vs_alternation']:.2g}]"
                ),
            }
        )
    return pd.DataFrame(rows)
