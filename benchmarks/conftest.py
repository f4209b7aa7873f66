"""Collects the GQ(λ) benchmark rows and prints them as one table at the end of the session.

Also records the CPU's data caches (from sysfs) in pytest-benchmark's machine info, so the
report can say, from the data, which level of the memory hierarchy each case's state fits in.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

_ROWS = pytest.StashKey[list[dict[str, Any]]]()
_CACHE_DIR = Path("/sys/devices/system/cpu/cpu0/cache")
_UNITS = {"K": 1024, "M": 1024**2, "G": 1024**3}


def cpu_caches(cache_dir: Path = _CACHE_DIR) -> list[dict[str, Any]]:
    """The data and unified caches of CPU 0, innermost first; empty where sysfs lacks them."""
    caches = []
    for index in sorted(cache_dir.glob("index*")):
        try:
            kind = (index / "type").read_text().strip()
            level = int((index / "level").read_text())
            size = (index / "size").read_text().strip()
            shared = (index / "shared_cpu_list").read_text().strip()
        except (OSError, ValueError):
            continue
        if kind == "Instruction" or not size:
            continue
        scale = _UNITS.get(size[-1], 1)
        caches.append(
            {
                "level": level,
                "type": kind,
                "size_bytes": int(size.rstrip("KMG")) * scale,
                "shared_cpu_list": shared,
            }
        )
    return sorted(caches, key=lambda c: c["level"])


def pytest_benchmark_update_machine_info(
    config: pytest.Config, machine_info: dict[str, Any]
) -> None:
    machine_info["caches"] = cpu_caches()


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_ROWS] = []


@pytest.fixture
def gq_rows(request: pytest.FixtureRequest) -> list[dict[str, Any]]:
    """Benchmarks append one dict per case; the terminal summary prints them."""
    return request.config.stash[_ROWS]


def pytest_terminal_summary(terminalreporter: Any, config: pytest.Config) -> None:
    rows = config.stash.get(_ROWS, [])
    if not rows:
        return
    tr = terminalreporter
    tr.section("GQ(λ) horde update")
    tr.write_line(
        f"{'D':>5} {'n':>6} {'phi':>11} {'µs/step':>10} {'steps/s':>10} {'updates/s':>10}"
        f" {'× loop':>7} {'state MB':>8} {'GB/s':>6} {'bound/s':>9} {'of bound':>8}"
    )
    for r in rows:
        tr.write_line(
            f"{r['n_demons']:>5} {r['n_features']:>6} {r['features']:>11}"
            f" {r['us_per_step']:>10.2f} {r['steps_per_s']:>10.3g} {r['updates_per_s']:>10.3g}"
            f" {r['speedup_vs_loop']:>7.1f} {r['state_bytes'] / 1e6:>8.3g}"
            f" {r['stream_GB_per_s']:>6.1f} {r['bound_steps_per_s']:>9.3g}"
            f" {r['fraction_of_bound']:>8.2f}"
        )
    tr.write_line(
        "GB/s: 48·D·n bytes / best time of an in-place stream x *= -1 over a (3, D·n) float64"
        " block (numpy or one-pass numba, whichever is faster); bound/s: 1 / that time, the"
        " fastest possible dense step; of bound: steps/s / bound/s."
    )
