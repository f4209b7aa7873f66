"""Collects the GQ(λ) benchmark rows and prints them as one table at the end of the session."""

from __future__ import annotations

from typing import Any

import pytest

_ROWS = pytest.StashKey[list[dict[str, Any]]]()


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
        f" {'× loop':>7} {'bound(np)':>9} {'bound(1p)':>9}"
    )
    for r in rows:
        tr.write_line(
            f"{r['n_demons']:>5} {r['n_features']:>6} {r['features']:>11}"
            f" {r['us_per_step']:>10.2f} {r['steps_per_s']:>10.3g} {r['updates_per_s']:>10.3g}"
            f" {r['speedup_vs_loop']:>7.1f} {r['fraction_of_bound_numpy_triad']:>9.2f}"
            f" {r['fraction_of_bound_one_pass_triad']:>9.2f}"
        )
    tr.write_line(
        "bound(np): fraction of 1/(48·D·n bytes / bandwidth of numpy `a[:] = b + s*c`, counted"
        " as 24 B/element); bound(1p): the same with a one-pass (numba) triad's bandwidth."
    )
