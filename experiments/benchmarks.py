"""``make bench``'s pytest-benchmark output (``data/bench/bench.json``) condensed into
``data/bench/summary.json`` (the machine, its caches, one row per case) and rendered into
``paper/benchmarks.md`` from ``paper/benchmarks.md.j2``, whose tables are this module's ``gq``,
``lam0``, ``nexting`` and ``wheel`` (``{{ table("benchmarks.gq") }}``). Speeds are ratios
against baselines measured in the same run. ``python -m experiments.benchmarks --help``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import tyro

from experiments.report import render
from horde.provenance import REPO_ROOT, atomic_write, atomic_write_json, git_commit


def _size(n_bytes: int) -> str:
    for unit, scale in (("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes} B"


def _fits_in(state_bytes: int, caches: list[dict[str, Any]]) -> str:
    """The innermost cache at least as large as the state, or DRAM; by size alone."""
    if not caches:
        return "unknown"
    for cache in caches:
        if state_bytes <= cache["size_bytes"]:
            return f"L{cache['level']} cache"
    return "DRAM"


_GQ_KEYS = ("n_demons", "n_features", "features", "n_active", "us_per_step", "steps_per_s",
            "updates_per_s", "speedup_vs_loop", "state_bytes")  # fmt: skip
_GQ_BOUND_KEYS = ("stream_numpy_GB_per_s", "stream_one_pass_GB_per_s", "stream_GB_per_s",
                  "bound_steps_per_s", "fraction_of_bound")  # fmt: skip


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _nexting_summary(extra: dict[str, Any]) -> dict[str, Any]:
    grouped = extra["rows"]["grouped"]["steps_per_s"]
    # the lazy learner's claims use its mean step time (its synchronisations included)
    lazy = extra["lazy_mean_steps_per_s"]
    return extra | {
        "grouped_steps_per_s": grouped,
        "meets_100_steps_per_s": _yes(grouped >= 100),
        "meets_3x_ungrouped": _yes(extra["grouped_vs_ungrouped"] >= 3),
        "meets_3x_before": _yes(extra["grouped_vs_before"] >= 3),
        "float32_max_rel_error_pct": 100 * extra["float32_max_rel_error"],
        "lazy_meets_100_steps_per_s": _yes(lazy >= 100),
        "lazy_meets_3x_ungrouped": _yes(extra["lazy_vs_ungrouped"] >= 3),
        "lazy_meets_1000_steps_per_s": _yes(lazy >= 1000),
    }


def summarise(bench: dict[str, Any]) -> dict[str, Any]:
    """The machine and one row per benchmark case, from pytest-benchmark's JSON."""
    machine = bench["machine_info"]
    caches = machine.get("caches", [])
    gq, wheel, lam0_rows, bounded_rows = [], [], [], []
    transaction: dict[str, Any] = {}
    nexting: dict[str, Any] = {}
    for case in bench["benchmarks"]:
        stats, extra, params = case["stats"], case["extra_info"], case.get("params") or {}
        if case["name"].startswith("test_update"):
            row = {key: extra[key] for key in _GQ_KEYS}
            row["state_fits_in"] = _fits_in(extra["state_bytes"], caches)
            gq.append(row | {key: extra[key] for key in _GQ_BOUND_KEYS})
        elif case["name"].startswith("test_bench_transaction"):
            transaction = extra | {
                "overhead_pct": 100.0 * extra["overhead"],
                "within_budget": _yes(extra["overhead"] <= 0.05),
            }
        elif case["name"].startswith("test_bench_lam0"):
            lam0_rows.append(dict(extra))
        elif case["name"].startswith("test_bench_bounded"):
            bounded_rows.append(dict(extra))
        elif case["name"].startswith("test_bench_nexting"):
            nexting = _nexting_summary(extra)
        elif case["name"].startswith("test_bench_wheel"):
            wheel.append(
                {key: params[key] for key in ("batch_size", "noise", "half_period")}
                | {
                    "us_per_step": stats["median"] * 1e6,
                    "wheel_steps_per_s": params["batch_size"] / stats["median"],
                }
            )
    lam0_rows.sort(key=lambda r: r["n_demons"] * r["n_features"])
    caches_text = ", ".join(
        f"L{c['level']} {_size(c['size_bytes'])} (CPUs {c['shared_cpu_list']})" for c in caches
    )
    return {
        "machine": {
            "cpu": machine["cpu"].get("brand_raw", machine.get("processor", "unknown")),
            "cores": machine["cpu"].get("count"),
            "python": machine["python_version"],
            "system": f"{machine['system']} {machine['machine']}",
            "caches": caches,
            "caches_text": caches_text or "not reported",
        },
        "datetime": bench["datetime"],
        "git_commit": git_commit(),
        "gq": gq,
        "transaction": transaction,
        "nexting": nexting,
        "lam0": {
            "rows": lam0_rows,
            # a microsecond call's timing noise is a few %: "slower" means by more than 5 %
            "never_slower": _yes(all(r["ratio"] >= 0.95 for r in lam0_rows)),
            "min_ratio": min((r["ratio"] for r in lam0_rows), default=float("nan")),
        },
        "bounded": {
            "rows": sorted(bounded_rows, key=lambda r: (r["learner"], r["eta"])),
            # issue 19's target: each bounded learner at least 2/3 of GQ(λ)'s speed
            "meet_two_thirds": _yes(all(r["speed_vs_gq"] >= 2 / 3 for r in bounded_rows)),
        },
        "wheel": sorted(wheel, key=lambda r: (r["batch_size"], r["half_period"], r["noise"])),
    }


#: per nexting case: its row's label, and the bytes one step streams (D demons, n features)
_NEXTING_LABELS = {
    "before": ("the kernel before this work (one trace per demon, w streamed)", "48·D·n"),
    "ungrouped": ("`GQLambda`, no trace groups (w skipped: η ≡ 0, w ≡ 0)", "32·D·n"),
    "grouped": ("`GQLambda(trace_groups=...)`, 4 shared traces", "16·D·n"),
    "grouped_float32": ("the same, `dtype=np.float32`", "8·D·n"),
    "lazy": ("`GQLambda(trace_groups=..., lazy=True)`, the O(k·D) lazy step", "24·k·D"),
    "lam0": ("λ = 0: `GQLambda` (its rule picks the dense kernel here)", "32·D·n"),
    "lam0_sparse_kernel": ("λ = 0: the O(k) sparse kernel forced", "128·3k·D"),
}


def _size_cell(r: dict[str, Any]) -> str:
    return f"{r['n_demons']} × {r['n_features']}"


def _bound(r: dict[str, Any]) -> dict[str, str]:
    return {
        "bound steps/s": f"{r['bound_steps_per_s']:.3g}",
        "of bound": f"{r['fraction_of_bound']:.2f}",
    }


def gq(summary: dict[str, Any]) -> pd.DataFrame:
    """One GQ(λ) update of D demons over n features, against the in-place stream's bound."""
    return pd.DataFrame(
        {
            "D × n": _size_cell(r),
            "features": r["features"],
            "µs/step": f"{r['us_per_step']:.1f}",
            "horde steps/s": f"{r['steps_per_s']:.3g}",
            "demon-feature updates/s": f"{r['updates_per_s']:.3g}",
            "× per-demon loop": f"{r['speedup_vs_loop']:.1f}",
            "state (MB)": f"{r['state_bytes'] / 1e6:.3g}",
            "state fits in": r["state_fits_in"],
            "stream GB/s": f"{r['stream_GB_per_s']:.1f}",
            **_bound(r),
        }
        for r in summary["gq"]
    )


def lam0(summary: dict[str, Any]) -> pd.DataFrame:
    """λ = 0 on sparse features against the dense kernel, per size."""
    return pd.DataFrame(
        {
            "D × n": _size_cell(r),
            "active": r["n_active"],
            "kernel for sparse": r["kernel"],
            "dense kernel steps/s": f"{r['dense_steps_per_s']:.3g}",
            "sparse steps/s": f"{r['sparse_steps_per_s']:.3g}",
            "dense / sparse time": f"{r['ratio']:.2f}",
        }
        for r in summary["lam0"]["rows"]
    )


def nexting(summary: dict[str, Any]) -> pd.DataFrame:
    """The nexting-size horde under each update."""
    return pd.DataFrame(
        {
            "update": _NEXTING_LABELS[name][0],
            "ms/step (median)": f"{r['ms_per_step']:.1f}",
            "horde steps/s (median)": f"{r['steps_per_s']:.3g}",
            "steps/s (mean)": f"{r['mean_steps_per_s']:.3g}",
            "bytes per step": f"{_NEXTING_LABELS[name][1]} = {r['bytes_per_step'] / 1e6:.0f} MB",
            **_bound(r),
        }
        for name, r in summary["nexting"]["rows"].items()
    )


def bounded(summary: dict[str, Any]) -> pd.DataFrame:
    """The bounded-trace learners against GQ(λ) in the same configuration, at nexting's size."""
    return pd.DataFrame(
        {
            "learner": f"`{r['learner']}`",
            "η": f"{r['eta']:g}",
            "µs/step": f"{r['us_per_step']:.0f}",
            "GQ(λ) µs/step": f"{r['gq_us_per_step']:.0f}",
            "speed / GQ(λ)'s": f"{r['speed_vs_gq']:.2f}",
        }
        for r in summary["bounded"]["rows"]
    )


def wheel(summary: dict[str, Any]) -> pd.DataFrame:
    """One control step of B wheels."""
    return pd.DataFrame(
        {
            "batch": r["batch_size"],
            "half period": r["half_period"],
            "encoder noise": f"{r['noise']:g}",
            "µs per control step": f"{r['us_per_step']:.1f}",
            "wheel-steps/s": f"{r['wheel_steps_per_s']:.3g}",
        }
        for r in summary["wheel"]
    )


PAGE_TEMPLATE = REPO_ROOT / "paper" / "benchmarks.md.j2"


@dataclass
class BenchReportSettings:
    """Condense data/bench/bench.json and render paper/benchmarks.md from it."""

    bench_json: Path = REPO_ROOT / "data" / "bench" / "bench.json"
    """pytest-benchmark's --benchmark-json output"""
    summary: Path = REPO_ROOT / "data" / "bench" / "summary.json"
    """the condensed summary (committed)"""
    template: Path = PAGE_TEMPLATE
    """the page's template (its tables are this module's functions)"""
    output: Path = REPO_ROOT / "paper" / "benchmarks.md"
    """the filled-in page"""


def render_page(summary: dict[str, Any], template: Path = PAGE_TEMPLATE) -> str:
    """``paper/benchmarks.md`` from the summary (a pure function of it)."""
    return render(template.read_text(), summary, template.parent)


def main(settings: BenchReportSettings) -> None:
    """Write the summary and the page from ``settings.bench_json``."""
    if not settings.bench_json.exists():
        raise SystemExit(f"{settings.bench_json} is missing: run `make bench`")
    summary = summarise(json.loads(settings.bench_json.read_text()))
    atomic_write_json(settings.summary, summary)
    text = render_page(summary, settings.template)
    atomic_write(settings.output, lambda tmp: tmp.write_text(text))
    print(f"wrote {settings.summary} and {settings.output}")


if __name__ == "__main__":
    main(tyro.cli(BenchReportSettings, prog="python -m experiments.benchmarks"))
