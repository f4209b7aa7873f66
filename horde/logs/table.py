"""The replay's printed table and warnings (:mod:`horde.logs.replay`), from its summary."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np

from horde.logs.advice import INITIAL_WEIGHT
from horde.logs.levels import level_line


class ReplaySettings(Protocol):
    """What the table reads of :class:`horde.logs.replay.ReplaySettings` (a protocol, so that
    this module, below the replay, does not import it)."""

    @property
    def log(self) -> Path: ...
    @property
    def alpha(self) -> float | str: ...
    @property
    def tolerance(self) -> float: ...
    @property
    def agreement(self) -> float: ...
    @property
    def stopped_below(self) -> float: ...
    @property
    def min_visits(self) -> int: ...


__all__ = ["report"]

MANY_STRETCHES = 20
"""a log with more stretches is summarised per surface (each stretch is in the JSON)"""


def report(summary: dict[str, Any], settings: ReplaySettings) -> tuple[str, list[str]]:
    """The printed table and the warnings (each one line) of a summary."""
    s, step_s = summary["state"], summary["step_s"]
    tol, w0 = 100 * settings.tolerance, INITIAL_WEIGHT

    def steps(k: float | None) -> str:
        return "–" if k is None else f"{k:.2f} ({k * step_s:.3g} s)"

    lines = [
        f"{settings.log.name}: {summary['rows']} steps of {step_s:.4g} s (median); state: level "
        f"{s['level']}, mode {s['mode']}; b(a|s) from {summary['probability_source']}",
        level_line(summary["levels"]["edges"], summary["levels"]["steps"], settings.stopped_below),
        f"{'surface':<12}{'predicted steps':>22}{'measured steps':>22}{'difference':>11}"
        f"{'visits':>8}{'censored':>9}  {'agrees':<7}converged",
    ]
    warnings: list[str] = []
    for p in summary["stretches"]:
        name, change = p["surface"], p["relative_change"]
        if p["converged"] is None:
            verdict = f"undetermined ({p['undetermined']})"
            warnings.append(f"{name}: convergence undetermined: {p['undetermined']}")
        else:
            verdict = "yes" if p["converged"] else "NO"
            verdict += f" ({100 * change:.2g}% change over the last {p['window_steps']})"
        d = p["relative_difference"]
        difference = "–" if d is None else f"{100 * d:+.1f}%"
        lines.append(
            f"{name:<12}{steps(p['predicted_steps']):>22}{steps(p['empirical_steps']):>22}"
            f"{difference:>11}{p['empirical_visits']:>8}{p['censored_visits']:>9}  "
            f"{'yes' if p['agrees'] else 'NO':<7}{verdict}"
        )
        if not p["agrees"]:
            warnings.append(f"{name}: does not agree: {p['disagrees_because']}")
        warnings += _stretch_warnings(p, settings)
    if len(summary["stretches"]) > MANY_STRETCHES:  # one line per surface, not per stretch
        lines[3:] = _per_surface(summary["stretches"], steps)
        warnings = _grouped(warnings, summary["stretches"])
    lines.append(
        "steps are the log's control steps; seconds are at its median step. Measured: the "
        "log's own STOP segments in the last half of each stretch. Agrees: the prediction is "
        f"within {100 * settings.agreement:.3g}% of the measured time and stays in [0, the "
        "log's longest stop] over the last window. Converged: the last two "
        f"windows' mean predictions differ by < {tol:.2g}% and the stretch's starting value "
        f"weighs (1 − α)^n ≤ {w0:g} after its n visits."
    )
    return "\n".join(lines), warnings


def _stretch_warnings(p: dict[str, Any], settings: ReplaySettings) -> list[str]:
    """The warnings (one line each) about one stretch's summary ``p``."""
    name, n, change = p["surface"], p["stop_visits"], p["relative_change"]
    tol, w0 = 100 * settings.tolerance, INITIAL_WEIGHT
    warnings = []
    if p["converged"] is False:  # name only the criteria that failed
        failed = []
        if change >= settings.tolerance:
            failed.append(
                f"the last two windows' mean predictions differ by {100 * change:.2g}% "
                f"(criterion < {tol:.2g}%)"
            )
        if p["initial_weight"] > w0:
            failed.append(
                f"the stretch's starting value still weighs (1 − α)^n = "
                f"{p['initial_weight']:.2g} (criterion ≤ {w0:g})"
            )
        warnings.append(f"{name}: not converged: " + " and ".join(failed))
    if p["too_few_visits"]:
        warnings.append(
            f"{name}: only {n} STOP step(s) in the reported state (fewer than --min-visits "
            f"{settings.min_visits}): the prediction rests on few samples"
        )
    if p["suggested_alpha"] is not None:
        warnings.append(
            f"{name}: short log for this α: after n = {n} visits the initial guess still "
            f"weighs (1 − α)^n > {w0:g}; suggested --alpha {p['suggested_alpha']:g} = "
            f"min(1 − {w0:g}^(1/n), 1/L), L = {_cap(p)}"
        )
    elif n >= 1 and (1.0 - float(settings.alpha)) ** n > w0:
        warnings.append(
            f"{name}: short log for this α: after n = {n} visits the initial guess still "
            f"weighs (1 − α)^n > {w0:g}, and no larger α ≤ 1/L, L = {_cap(p)}, can lower "
            "it: the stretch needs more STOP visits"
        )
    return warnings


def _cap(p: dict[str, Any]) -> str:
    """What the suggested α's cap 1/L was made from."""
    run, cap = p["longest_stop_run"], p.get("alpha_cap_length", p["longest_stop_run"])
    if cap == run:
        return f"{run} the longest STOP run"
    return f"{cap} the log's largest trace (above the longest STOP run, {run})"


def _per_surface(stretches: list[dict[str, Any]], steps: Any) -> list[str]:
    """One table line per surface label: its stretches, how many agree and converged, and the
    medians of their predicted and measured times and of their relative differences."""
    by_surface: dict[str, list[dict[str, Any]]] = {}
    for p in stretches:
        by_surface.setdefault(p["surface"], []).append(p)
    lines = [
        f"{len(stretches)} stretches on {len(by_surface)} surface(s), each in the JSON; per "
        "surface, medians over its stretches:",
        f"{'surface':<12}{'predicted steps':>22}{'measured steps':>22}{'difference':>11}"
        f"{'stretches':>10}{'agree':>7}{'converged':>10}",
    ]

    def median(key: str, parts: list[dict[str, Any]]) -> float | None:
        x = [p[key] for p in parts if p[key] is not None]
        return float(np.median(x)) if x else None

    for name, parts in by_surface.items():
        d = median("relative_difference", parts)
        lines.append(
            f"{name:<12}{steps(median('predicted_steps', parts)):>22}"
            f"{steps(median('empirical_steps', parts)):>22}"
            f"{'–' if d is None else f'{100 * d:+.1f}%':>11}{len(parts):>10}"
            f"{sum(bool(p['agrees']) for p in parts):>7}"
            f"{sum(p['converged'] is True for p in parts):>10}"
        )
    return lines


def _grouped(warnings: list[str], stretches: list[dict[str, Any]]) -> list[str]:
    """The warnings of many stretches, one per surface and kind ("not converged", ...): how
    many of the surface's stretches it concerns, and the first one in full."""
    total: dict[str, int] = {}
    for p in stretches:
        total[p["surface"]] = total.get(p["surface"], 0) + 1
    groups: dict[tuple[str, str], list[str]] = {}
    for warning in warnings:
        name, _, rest = warning.partition(": ")
        kind = rest.partition(":")[0]
        groups.setdefault((name, kind), []).append(warning)
    return [
        f"{name}: {len(items)} of {total.get(name, len(items))} stretches: {kind} (the first: "
        f"{items[0].partition(': ')[2]})"
        for (name, kind), items in groups.items()
    ]
