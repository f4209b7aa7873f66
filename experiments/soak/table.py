"""``paper/soak.md`` from the soak's results file (see :mod:`experiments.soak`)."""

from __future__ import annotations

from typing import Any

from experiments.soak.settings import SoakSettings

__all__ = ["format_kb", "format_mb", "render_table"]


def format_mb(n_bytes: float | None) -> str:
    return "n/a" if n_bytes is None else f"{n_bytes / 1e6:.2f}"


def format_kb(n_bytes: float | None) -> str:
    return "n/a" if n_bytes is None else f"{n_bytes / 1e3:+.0f}"


def _segments_note(results: dict[str, Any]) -> str:
    """A sentence on the runs that were stopped and resumed (none: the empty string)."""
    resumed = {
        key: len(results[key]["segments"])
        for key in ("fig1_stream", "horde")
        if len(results[key].get("segments", ())) > 1
    }
    if not resumed:
        return ""
    runs = ", ".join(f"{key} in {n}" for key, n in resumed.items())
    return (
        f" Stopped and resumed from checkpoints, runs ran in several processes ({runs}):"
        " memory is judged within each process after its own warm-up, and a row shows the"
        " process that grew most."
    )


def _largest_note(results: dict[str, Any]) -> str:
    """Which horde demon holds the largest |θ|, against the bound on its true answer."""
    h = results["horde"]
    if "largest_theta_demon" not in h:  # results written before the soak recorded it
        return ""
    beyond = h["demons_beyond_twice_answer_bound"]
    which = (
        "no demon ends with a |θ| more than twice its bound"
        if beyond == 0
        else f"{beyond} of {results['settings']['horde_questions']} demons end with a |θ| more"
        " than twice their bound: finite, but far from any true answer (off-policy GQ(λ) at"
        " this α, with ρ up to 2/ε)"
    )
    return (
        f"In the horde it is demon `{h['largest_theta_demon']}`'s, whose true answer is at most"
        f" {h['largest_theta_demon_answer_bound']:.4g} in magnitude (max |cumulant| / (1 − γ));"
        f" {which}. "
    )


def render_table(results: dict[str, Any]) -> str:
    """``paper/soak.md`` from the results file's content."""
    rows = []
    labels = {
        "fig1_stream": "Fig. 1 stream (time-to-stop demon, one robot)",
        "horde": f"Horde of {results['settings']['horde_questions']} demons",
    }
    for key, label in labels.items():
        r = results[key]
        rows.append(
            f"| {label} | {r['steps']:,} | {r['wall_time_s']:.0f} | {r['us_per_step']:.1f} | "
            f"{format_mb(r['rss_start_bytes'])} | {format_mb(r['rss_end_bytes'])} | "
            f"{format_kb(r['rss_growth_bytes'])} | {format_kb(r['rss_peak_growth_bytes'])} | "
            f"{r['max_abs_theta']:.4g} | {'yes' if r['finite'] else 'NO'} | "
            f"{'yes' if r['memory_flat'] else 'NO'} |"
        )
    s = results["settings"]
    memory = s.get("memory", s)  # results written before the memory check had its own group
    meta = results["metadata"]
    full = SoakSettings()
    size = (
        f"This is the full soak ({full.stream_steps:,} and {full.horde_steps:,} steps)."
        if (s["stream_steps"], s["horde_steps"]) == (full.stream_steps, full.horde_steps)
        else f"This is a shortened run: `make soak` runs {full.stream_steps:,} steps of the"
        f" stream and {full.horde_steps:,} of the horde; this table shows {s['stream_steps']:,}"
        f" and {s['horde_steps']:,}."
    )
    return "\n".join(
        [
            "# Soak: a long run stays finite and keeps its memory flat",
            "",
            "Written by `make soak` (`python -m experiments.soak`) from"
            " `data/soak/soak_results.json`; do not edit by hand.",
            "",
            "| run | steps | wall time [s] | µs/step | memory at start [MB] | memory at end [MB] "
            "| growth [kB] | peak growth [kB] | max abs θ | finite | memory flat |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            "Memory is the resident set size (`VmRSS`), read every"
            f" {memory['sample_every']:,} steps;"
            f' "at start" is after {memory["warmup_steps"]:,} steps of warm-up. Flat means that'
            f" neither the end nor any sample exceeds the start by more than"
            f" {memory['max_growth_bytes'] / 1e6:g} MB. Half of each run is on wood, half"
            " suspended."
            f" Max abs θ is the largest |θ| at the end. {_largest_note(results)}{size}"
            f"{_segments_note(results)}",
            "",
            f"Commit `{meta['git_commit']}`, horde {meta['horde_version']}, Python"
            f" {meta['python']}, numpy {meta['numpy']}, on `{meta['platform']}`"
            f" ({meta['created_utc']}); wall times are of a machine shared with other jobs.",
            "",
        ]
    )
