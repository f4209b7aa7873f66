"""``paper/soak.md`` from the soak's results file (see :mod:`experiments.soak`), through the
template ``paper/soak.md.j2`` (the conventions of :mod:`experiments.report`)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from experiments.paths import REPO_ROOT
from experiments.report import markdown, render
from experiments.soak.settings import SoakSettings

__all__ = ["format_kb", "format_mb", "render_table", "runs"]

TEMPLATE = REPO_ROOT / "paper" / "soak.md.j2"


def format_mb(n_bytes: float | None) -> str:
    return "n/a" if n_bytes is None else f"{n_bytes / 1e6:.2f}"


def format_kb(n_bytes: float | None) -> str:
    return "n/a" if n_bytes is None else f"{n_bytes / 1e3:+.0f}"


def runs(results: dict[str, Any]) -> pd.DataFrame:
    """One row per run: its length, speed, memory and whether it stayed finite and flat."""
    labels = {
        "fig1_stream": "Fig. 1 stream (time-to-stop demon, one robot)",
        "horde": f"Horde of {results['settings']['horde_questions']} demons",
    }
    return pd.DataFrame(
        {
            "run": label,
            "steps": f"{r['steps']:,}",
            "wall time [s]": f"{r['wall_time_s']:.0f}",
            "µs/step": f"{r['us_per_step']:.1f}",
            "memory at start [MB]": format_mb(r["rss_start_bytes"]),
            "memory at end [MB]": format_mb(r["rss_end_bytes"]),
            "growth [kB]": format_kb(r["rss_growth_bytes"]),
            "peak growth [kB]": format_kb(r["rss_peak_growth_bytes"]),
            "max abs θ": f"{r['max_abs_theta']:.4g}",
            "finite": "yes" if r["finite"] else "NO",
            "memory flat": "yes" if r["memory_flat"] else "NO",
        }
        for key, label in labels.items()
        for r in [results[key]]
    )


def render_table(results: dict[str, Any]) -> str:
    """``paper/soak.md`` from the results file's content."""
    s = results["settings"]
    return render(
        TEMPLATE.read_text(),
        results
        | {
            "runs": markdown(runs(results)),
            "memory": s.get("memory", s),  # results written before memory had its own group
            "full": SoakSettings(),
            # the runs that were stopped and resumed, with their number of processes
            "resumed": {
                k: len(results[k]["segments"])
                for k in ("fig1_stream", "horde")
                if len(results[k].get("segments", ())) > 1
            },
        },
        TEMPLATE.parent,
    )
