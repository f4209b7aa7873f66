"""The curiosity study's tidy tables, summaries, tests and verdicts (numbers and booleans only).

The best alternation and the best curiosity behaviour of each (measure, phase) cell are
*selected* by restricted mean (phase-mean error for the Mann-Whitney tests) and then tested, so
the raw p-values are optimistic. Every p-value the report concludes from (per cell: curiosity
against the best alternation and against the square wave, by log-rank and by Mann-Whitney on
the phase-mean error; every noise-against-clean test) forms one family, Holm-adjusted; the
verdicts rest on the adjusted values. Every run uses the same seed, so the samples compared are
correlated (common random numbers), which the two-sample tests ignore.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from experiments.common.convergence import convergence_stats
from experiments.common.stats import holm, logrank, mannwhitney_p, mean_ci
from experiments.curiosity.settings import MEASURES, PHASES

__all__ = ["SIGNIFICANCE", "finite_or_none", "run_key", "study", "summarise"]

#: the level of the tests (on Holm-adjusted p-values for the verdicts)
SIGNIFICANCE = 0.05
Record = dict[str, Any]


def run_key(r: Record) -> str:
    """A run's name in results.json: the behaviour for a clean run, else behaviour@condition."""
    return r["behaviour"] if r["condition"] == "clean" else f"{r['behaviour']}@{r['condition']}"


def _tidy(r: Record) -> tuple[list[Record], list[Record]]:
    """One run's result as per-robot rows and as error-curve rows."""
    rows, curves = [], []
    for measure in MEASURES:
        for phase in PHASES:
            p, m = r[phase], r[phase][measure]
            keys = {"behaviour": r["behaviour"], "condition": r["condition"], "phase": phase}
            for robot, step in enumerate(m["convergence_step"]):
                rows.append(
                    {
                        **keys,
                        "surface": p["surface"],
                        "measure": measure,
                        "robot": robot,
                        "converged": step is not None,
                        "convergence_step": step,
                        "final_error": m["final_error"][robot],
                        "mean_error": m["mean_error"][robot],
                        "phase_task_reward": p["task_reward"][robot],
                        "task_reward": r["task_reward"][robot],
                        **{k: p[k][robot] for k in ("curiosity_reward", "late_curiosity_reward")},
                        **{k: p[k][robot] for k in ("fig1_truth", "error_vs_full_speed")},
                        "diverged": r["diverged_at"][robot] >= 0,
                    }
                )
            columns = zip(
                m["curve_t"], m["curve_median"], m["curve_lo"], m["curve_hi"], strict=True
            )
            curves += [
                {**keys, "measure": measure, "t": t, "median": med, "lo": lo, "hi": hi}
                for t, med, lo, hi in columns
            ]
    return rows, curves


def _floats(values: Sequence[float | None], missing: float | None = None) -> np.ndarray:
    """``values`` as floats; missing ones (None, NaN) dropped (``missing`` None) or filled."""
    x = np.asarray(values, dtype=np.float64)
    return x[~np.isnan(x)] if missing is None else np.where(np.isnan(x), missing, x)


def finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _cell_summary(r: Record, phase: str, measure: str) -> Record:
    """The numbers of one run's phase and measure, over its robots."""
    p, m = r[phase], r[phase][measure]
    s = convergence_stats(m["convergence_step"], int(p["steps"]))
    task = _floats(r["task_reward"])
    s["task_reward_mean"] = float(np.mean(task))
    s["task_reward_ci95"] = mean_ci(list(task))[1]
    s["phase_task_reward_mean"] = float(np.mean(_floats(p["task_reward"])))
    s["n_diverged"] = sum(d >= 0 for d in r["diverged_at"])
    s["stop_fraction_mean"] = float(np.mean(_floats(p["stop_fraction"])))
    s["n_reachable_states"] = len(p["reachable_states"])
    if p.get("bandit_arm_probabilities") is not None:
        s["bandit_arm_probabilities"] = p["bandit_arm_probabilities"]
    s["curiosity_reward_mean"] = float(np.mean(_floats(p["curiosity_reward"])))
    s["late_curiosity_reward_mean"] = float(np.mean(_floats(p["late_curiosity_reward"])))
    vs_full = _floats(p["error_vs_full_speed"], math.inf)
    s["error_vs_full_speed_median"] = finite_or_none(float(np.median(vs_full)))
    known = _floats(p["fig1_truth"])
    s["fig1_truth_mean"] = float(np.mean(known)) if known.size else None
    s["full_speed_truth"] = p["full_speed_truth"]
    s["mean_error_mean"], s["mean_error_ci95"] = mean_ci(list(_floats(m["mean_error"])))
    finals = _floats(m["final_error"], math.inf)
    s["final_error_median"] = finite_or_none(float(np.median(finals)))
    return s


def summarise(results: list[Record]) -> tuple[Record, pd.DataFrame, pd.DataFrame]:
    """The ``curiosity`` part of results.json, the tidy per-seed table and the error curves.

    ``curiosity[run][measure]`` holds the after-the-change numbers, and
    ``curiosity[run][measure]["from_scratch"]`` the same for the wood phase.
    """
    rows, curves = [], []
    for r in results:
        robot_rows, curve_rows = _tidy(r)
        rows += robot_rows
        curves += curve_rows
    summary = {
        run_key(r): {
            m: {
                **_cell_summary(r, "after_change", m),
                "from_scratch": _cell_summary(r, "from_scratch", m),
            }
            for m in MEASURES
        }
        for r in results
    }
    return summary, pd.DataFrame(rows), pd.DataFrame(curves)


def _unique_min(names: Sequence[str], key: Callable[[str], float]) -> str | None:
    """The name with the smallest key, or None if several share it (a tie names no best)."""
    low = min(key(name) for name in names)
    tied = [name for name in names if key(name) == low]
    return tied[0] if len(tied) == 1 else None


def _cell_tests(
    runs: dict[str, Record], rm: dict[str, float], horizon: int, alts: list[str], curious: list[str]
) -> Record:
    """Curiosity's best against the best alternation and the square wave in one (measure, phase)
    cell, from each clean run's numbers there (``runs``) and restricted means (``rm``)."""

    def mean_err(name: str) -> float:
        return float(np.mean(runs[name]["mean_error"]))

    def mw(a: str, b: str) -> float:
        return mannwhitney_p(runs[a]["mean_error"], runs[b]["mean_error"])

    def lr(a: str, b: str) -> Record:
        return logrank(runs[a]["convergence_step"], runs[b]["convergence_step"], horizon)

    square, no_test = "square_wave_task", {"statistic": None, "p_value": None}
    # every robot of every candidate censored: all tie, and none is named best
    all_tied = all(rm[name] == horizon for name in (*alts, *curious))
    best_alt = None if all_tied else _unique_min(alts, rm.__getitem__)
    best_cur = None if all_tied else _unique_min(curious, rm.__getitem__)
    best_alt_err, best_cur_err = min(alts, key=mean_err), min(curious, key=mean_err)
    return {
        "all_tied": all_tied,
        "best_alternation": best_alt,
        "best_curiosity": best_cur,
        "best_alternation_restricted_mean": min(rm[name] for name in alts),
        "best_curiosity_restricted_mean": min(rm[name] for name in curious),
        "square_wave_restricted_mean": rm[square],
        "curiosity_vs_alternation": lr(best_cur, best_alt) if best_cur and best_alt else no_test,
        "curiosity_vs_square_wave": lr(best_cur, square) if best_cur else dict(no_test),
        "best_alternation_by_error": best_alt_err,
        "best_curiosity_by_error": best_cur_err,
        "best_alternation_mean_error": mean_err(best_alt_err),
        "best_curiosity_mean_error": mean_err(best_cur_err),
        "square_wave_mean_error": mean_err(square),
        "mean_error_mannwhitney_p_vs_alternation": mw(best_cur_err, best_alt_err),
        "mean_error_mannwhitney_p_vs_square_wave": mw(best_cur_err, square),
        # the behaviour picked by convergence time, on the never-censored measure: the two
        # measures may disagree
        "best_curiosity_by_steps_mean_error": mean_err(best_cur) if best_cur else None,
        "best_curiosity_by_steps_mannwhitney_p_vs_square_wave": mw(best_cur, square)
        if best_cur
        else None,
    }


def _holm_slots(t: Record) -> dict[str, tuple[Record, str, str]]:
    """A cell's tests in the Holm family: name → (the dict holding the p-value, its key, the key
    its adjusted value goes to)."""
    return {
        "curiosity_vs_alternation": (t["curiosity_vs_alternation"], "p_value", "p_holm"),
        "curiosity_vs_square_wave": (t["curiosity_vs_square_wave"], "p_value", "p_holm"),
        "mean_error_vs_alternation": (
            t,
            "mean_error_mannwhitney_p_vs_alternation",
            "mean_error_holm_p_vs_alternation",
        ),
        "mean_error_vs_square_wave": (
            t,
            "best_curiosity_by_steps_mannwhitney_p_vs_square_wave",
            "best_curiosity_by_steps_holm_p_vs_square_wave",
        ),
    }


def _significant(p: float | None) -> bool:
    return p is not None and p < SIGNIFICANCE


def study(results: list[Record], summary: Record) -> Record:
    """``curiosity_study`` of results.json: the tests, their Holm family and the verdicts."""
    by_name = {run_key(r): r for r in results}
    clean = [r["behaviour"] for r in results if r["condition"] == "clean"]
    alternations = [name for name in clean if name.startswith("alternate_")]
    curious = [name for name in clean if name.startswith(("curiosity", "blend"))]
    out: Record = {"tests": {}, "mean_error_rank": {}}
    for measure in MEASURES:
        for phase in PHASES:
            runs = {name: by_name[name][phase][measure] for name in clean}
            # every clean behaviour ranked by its phase-mean error (1 = lowest)
            order = sorted(clean, key=lambda name: float(np.mean(runs[name]["mean_error"])))
            rank = {"n_behaviours": len(order), **{name: i + 1 for i, name in enumerate(order)}}
            out["mean_error_rank"].setdefault(measure, {})[phase] = rank
            if alternations and curious and "square_wave_task" in clean:
                cells = {name: summary[name][measure] for name in clean}
                cells = {n: s if phase == "after_change" else s[phase] for n, s in cells.items()}
                rm = {name: float(s["restricted_mean_steps"]) for name, s in cells.items()}
                horizon = by_name[alternations[0]][phase]["steps"]
                tests = _cell_tests(runs, rm, horizon, alternations, curious)
                out["tests"].setdefault(measure, {})[phase] = tests
    # noise against clean: each noisy run's Fig. 1 state convergence against its clean run's
    out["noise_tests"] = {
        name: {
            phase: logrank(
                r[phase]["fig1_state"]["convergence_step"],
                by_name[r["behaviour"]][phase]["fig1_state"]["convergence_step"],
                r[phase]["steps"],
            )
            for phase in PHASES
        }
        for name, r in by_name.items()
        if "@" in name and r["behaviour"] in by_name
    }
    slots = {
        f"{measure}.{phase}.{name}": slot
        for measure, by_phase in out["tests"].items()
        for phase, t in by_phase.items()
        for name, slot in _holm_slots(t).items()
    }
    for name, by_phase in out["noise_tests"].items():
        slots |= {
            f"noise.{name}.{phase}": (t, "p_value", "p_holm") for phase, t in by_phase.items()
        }
    family = {key: holder[raw] for key, (holder, raw, _) in slots.items()}
    adjusted = holm(family)
    for key, (holder, _, to) in slots.items():
        holder[to] = adjusted[key]
    for by_phase in out["tests"].values():
        for t in by_phase.values():
            _verdicts(t)
    noise_keys = [k for k in family if k.startswith("noise.") and family[k] is not None]
    out["noise_summary"] = {
        "n_tests": len(noise_keys),
        "n_significant": sum(_significant(family[k]) for k in noise_keys),
        "significant": [k.removeprefix("noise.") for k in noise_keys if _significant(family[k])],
        "n_significant_holm": sum(_significant(adjusted[k]) for k in noise_keys),
    }
    out["holm"] = {
        "family_size": sum(p is not None for p in family.values()),
        "adjusted": adjusted,
        "raw": family,
        "significant_raw_not_holm": sorted(
            k for k in family if _significant(family[k]) and not _significant(adjusted[k])
        ),
    }
    out["overall"] = _overall(out["tests"])
    out["n_seeds_per_behaviour"] = len(results[0]["diverged_at"]) if results else 0
    return out


def _verdicts(t: Record) -> None:
    """The cell's verdicts, as booleans: a verdict needs a significant test after Holm."""
    p_alt = t["curiosity_vs_alternation"]["p_holm"]
    t["verdict"] = {
        "tested": p_alt is not None and not t["all_tied"],
        "significant": _significant(p_alt) and not t["all_tied"],
        "curiosity_at_least_as_fast": t["best_curiosity_restricted_mean"]
        <= t["best_alternation_restricted_mean"],
    }
    t["verdict_by_mean_error"] = {
        "significant": _significant(t["mean_error_holm_p_vs_alternation"]),
        "curiosity_at_least_as_good": t["best_curiosity_mean_error"]
        <= t["best_alternation_mean_error"],
    }


def _overall(tests: dict[str, Record]) -> Record:
    """Plainly: "no" if some cell shows curiosity significantly slower and none significantly
    faster; "yes" the other way round; "undecided" if none is significant; else "mixed"."""
    verdicts = [t["verdict"] for by_phase in tests.values() for t in by_phase.values()]
    yes = sum(v["significant"] and v["curiosity_at_least_as_fast"] for v in verdicts)
    no = sum(v["significant"] and not v["curiosity_at_least_as_fast"] for v in verdicts)
    return {
        "yes": yes > 0 and no == 0,
        "no": no > 0 and yes == 0,
        "undecided": yes == 0 and no == 0,
        "mixed": yes > 0 and no > 0,
        "n_cells_yes": yes,
        "n_cells_no": no,
    }
