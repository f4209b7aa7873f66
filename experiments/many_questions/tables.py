"""The report's table of the many-questions horde, from data/results.json alone."""

from __future__ import annotations

from typing import Any

import pandas as pd


def _family(name: str) -> str:
    """A family's name for a Markdown cell: "speed|STOP" → "speed, π = STOP" (no bar)."""
    signal, _, policy = name.partition("|")
    return f"{signal}, π = {policy}" if policy else name.replace("_", " ")


def _steps(x: float | None) -> str:
    return "not within at the end" if x is None else f"{x:.0f}"


def families(results: dict[str, Any]) -> pd.DataFrame:
    """One row per family and one for all questions: size, the fraction within 10% at the end
    of each phase, the median error, and the (re-)convergence steps."""
    r = results["many_questions"]
    phases = list(r["by_phase"])
    everything = {**r, "n": r["n_questions"]}
    rows = [*r["families"].items(), ("**all**", everything)]
    return pd.DataFrame(
        {
            "family": _family(name),
            "questions": f["n"],
            "off-policy": f["n_off_policy"],
            **{
                f"within 10%, end of {p}": f"{f['by_phase'][p]['fraction_within_10pct']:.0%}"
                for p in phases
            },
            "median error (worse phase)": (
                "∞" if f["median_relative_error"] is None else f"{f['median_relative_error']:.1%}"
            ),
            f"steps to converge ({phases[0]})": _steps(f["convergence_steps"]),
            f"steps to re-converge ({phases[-1]})": _steps(f["reconvergence_steps"]),
        }
        for name, f in rows
    )
