"""The curiosity study's report tables, from data/results.json alone
(``{{ table:curiosity_… }}``)."""

from __future__ import annotations

from typing import Any

from experiments.table_columns import Column, Record, records_table
from experiments.tables import table

__all__ = ["MIN_ROBOTS_FOR_SHOWN_CI", "shown_ci"]

#: tables and the figure show a convergence interval only over at least this many robots: a
#: t-interval over two (t = 12.7) says nothing useful; results.json holds it from two on
MIN_ROBOTS_FOR_SHOWN_CI = 3


def _fmt(x: float | None, spec: str = ".0f") -> str:
    return "—" if x is None else format(x, spec)


def _ci(ci: list[float] | None) -> str:
    return "—" if ci is None else f"[{ci[0]:.0f}, {ci[1]:.0f}]"


def shown_ci(s: Record) -> list[float] | None:
    """The convergence interval that tables and the figure show (see MIN_ROBOTS_FOR_SHOWN_CI)."""
    ci = s["convergence_steps_ci95"]
    return ci if ci is not None and s["n_converged"] >= MIN_ROBOTS_FOR_SHOWN_CI else None


def _mean_with_ci(s: Record) -> str:
    if s["convergence_steps_mean"] is None:
        return "—"
    if shown_ci(s) is None:
        return f"{_fmt(s['convergence_steps_mean'])} (n = {s['n_converged']})"
    return f"{_fmt(s['convergence_steps_mean'])} {_ci(s['convergence_steps_ci95'])}"


BEHAVIOUR = Column("behaviour", "`{behaviour}`")

#: one record per behaviour: its summary after the change, with ``from_scratch`` inside
CONVERGENCE_COLUMNS = (
    BEHAVIOUR,
    Column("from scratch: converged", "{from_scratch.n_converged}/{from_scratch.n_seeds}"),
    Column("mean steps [95% CI]", lambda s: _mean_with_ci(s["from_scratch"])),
    Column("after change: converged", "{n_converged}/{n_seeds}"),
    Column("mean steps [95% CI]", _mean_with_ci),
    Column(
        "restricted mean after change",
        lambda s: f"{s['restricted_mean_steps']:.0f} {_ci(s['restricted_mean_ci95'])}",
    ),
    Column("task reward", "{task_reward_mean:.3f}"),
)


def _convergence_table(results: dict[str, Any], measure: str, clean: bool) -> str:
    """Per behaviour, clean (``clean``) or under a condition (``name@condition``)."""
    records = [
        {"behaviour": name, **entry[measure]}
        for name, entry in results["curiosity"].items()
        if ("@" in name) != clean
    ]
    return records_table(CONVERGENCE_COLUMNS, records)


@table("curiosity_fig1_state")
def fig1_state_table(results: dict[str, Any]) -> str:
    """Convergence of Q((7, STOP), STOP) per behaviour (clean condition)."""
    return _convergence_table(results, "fig1_state", clean=True)


@table("curiosity_all_states")
def all_states_table(results: dict[str, Any]) -> str:
    """Convergence over every reachable state per behaviour (clean condition)."""
    return _convergence_table(results, "all_states", clean=True)


@table("curiosity_noise")
def noise_table(results: dict[str, Any]) -> str:
    """Fig. 1 state convergence under encoder noise and distractor demons."""
    return _convergence_table(results, "fig1_state", clean=False)


def _tests(results: dict[str, Any]) -> list[dict[str, Any]]:
    """One record per measure and phase: the study's tests, with ``measure`` and ``phase``."""
    return [
        {"measure": measure, "phase": phase, **t}
        for measure, by_phase in results["curiosity_study"]["tests"].items()
        for phase, t in by_phase.items()
    ]


def _best(t: Record, kind: str) -> str:
    """The best behaviour of ``kind`` ("curiosity", "alternation") with its restricted mean."""
    name, mean = t[f"best_{kind}"], t[f"best_{kind}_restricted_mean"]
    label = "all tie" if t.get("all_tied", False) else "tie for best" if name is None else None
    return f"{label or f'`{name}`'} ({mean:.0f})"


def _p_with_holm(test: Record) -> str:
    if test["p_value"] is None:
        return "—"
    return f"{test['p_value']:.3g} [{_fmt(test.get('p_holm'), '.3g')}]"


TESTS_COLUMNS = (
    Column("measure, phase", lambda t: f"{t['measure']}.{t['phase']}".replace(".", ", ")),
    Column("best curiosity", lambda t: _best(t, "curiosity")),
    Column("best alternation", lambda t: _best(t, "alternation")),
    Column("log-rank p (vs alt.) [Holm]", lambda t: _p_with_holm(t["curiosity_vs_alternation"])),
    Column(
        "log-rank p (vs square wave) [Holm]",
        lambda t: _p_with_holm(t["curiosity_vs_square_wave"]),
    ),
    Column("at least as efficient?", lambda t: verdict_words(t)),
)


@table("curiosity_tests")
def tests_table(results: dict[str, Any]) -> str:
    """Best curiosity behaviour against the best alternation and the square wave."""
    return records_table(TESTS_COLUMNS, _tests(results))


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


def _converged(summary: dict[str, Any], name: str, measure: str, phase: str) -> str:
    s = summary[name][measure]
    s = s if phase == "after_change" else s[phase]
    mean = s["convergence_steps_mean"]
    where = "" if mean is None else f", mean {mean:.0f}"
    return f"`{name}`: {s['n_converged']}/{s['n_seeds']}{where}"


def _who_converged(summary: dict[str, Any], t: Record) -> str:
    """The converged robots of the best curiosity and alternation behaviours and the square
    wave, for the test ``t``'s measure and phase."""
    named = [name for name in (t["best_curiosity"], t["best_alternation"]) if name is not None]
    who = "; ".join(
        _converged(summary, name, t["measure"], t["phase"]) for name in (*named, "square_wave_task")
    )
    if t["all_tied"]:
        return "every alternation and curiosity robot censored (all tie); " + who
    return who


@table("curiosity_headline")
def headline_table(results: dict[str, Any]) -> str:
    """Per measure and phase: who converged, the log-rank test and the phase-mean errors."""
    summary = results["curiosity"]
    columns = (
        Column("measure, phase", lambda t: f"{t['measure']}, {t['phase']}".replace("_", " ")),
        Column("converged (robots, mean steps)", lambda t: _who_converged(summary, t)),
        Column(
            "log-rank p, curiosity vs alt. [Holm]",
            "{curiosity_vs_alternation.p_value:.2g} [{curiosity_vs_alternation.p_holm:.2g}]",
            missing="—",
        ),
        Column(
            "phase-mean error: best curiosity vs best alternation",
            "{best_curiosity_mean_error:.3f} (`{best_curiosity_by_error}`) vs "
            "{best_alternation_mean_error:.3f} (`{best_alternation_by_error}`)",
        ),
        Column(
            "Mann-Whitney p [Holm]",
            "{mean_error_mannwhitney_p_vs_alternation:.2g}"
            " [{mean_error_holm_p_vs_alternation:.2g}]",
        ),
    )
    return records_table(columns, _tests(results))
