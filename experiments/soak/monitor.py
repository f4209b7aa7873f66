"""The soak's monitor: θ finite, resident memory flat within each process (see
:mod:`experiments.soak`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from experiments.soak.settings import MemoryCheckSettings

_STATUS = Path("/proc/self/status")


def resident_bytes() -> int:
    """This process's resident set size (``VmRSS``), in bytes."""
    for line in _STATUS.read_text().splitlines():
        if line.startswith("VmRSS:"):
            value, unit = line.split()[1:3]
            if unit != "kB":
                raise RuntimeError(f"unexpected VmRSS unit {unit!r} in {_STATUS}")
            return int(value) * 1024
    raise RuntimeError(f"no VmRSS line in {_STATUS}")


class Monitor:
    """Samples resident memory and checks θ's finiteness every ``sample_every`` steps.

    Memory is judged per *segment*, the steps one process ran: a segment's start is its first
    sample ``warmup_steps`` or more after the segment began (a resumed process sits on another
    baseline). A segment too short to reach its start is not judged (``memory_flat`` null)."""

    def __init__(self, settings: MemoryCheckSettings, theta: Callable[[], np.ndarray]) -> None:
        self.settings, self.theta = settings, theta
        self.samples: list[list[int]] = []
        self.max_abs_theta = 0.0
        self.segments: list[dict[str, Any]] = []

    def begin_segment(self, step: int) -> None:
        self.segments.append({"first_step": step, "last_step": step, "wall_time_s": 0.0,
                              "start_step": None, "rss_start_bytes": None, "rss_max_bytes": None,
                              "rss_end_bytes": None})  # fmt: skip
        self._clock = time.perf_counter()

    def sample(self, step: int) -> None:
        theta = self.theta()
        if not np.isfinite(theta).all():
            raise FloatingPointError(f"θ is not finite at step {step}")
        self.max_abs_theta = max(self.max_abs_theta, float(np.abs(theta).max()))
        rss = resident_bytes()
        self.samples.append([step, rss])
        segment = self.segments[-1]
        segment["last_step"] = step
        segment["wall_time_s"] += time.perf_counter() - self._clock
        self._clock = time.perf_counter()
        if step >= segment["first_step"] + self.settings.warmup_steps:
            if segment["rss_start_bytes"] is None:
                segment["rss_start_bytes"], segment["start_step"] = rss, step
            segment["rss_max_bytes"] = max(segment["rss_max_bytes"] or rss, rss)
            segment["rss_end_bytes"] = rss

    def get_state(self) -> dict[str, Any]:
        return {"samples": self.samples, "max_abs_theta": self.max_abs_theta,
                "segments": self.segments}  # fmt: skip

    def set_state(self, state: dict[str, Any]) -> None:
        self.samples, self.segments = list(state["samples"]), list(state["segments"])
        self.max_abs_theta = float(state["max_abs_theta"])

    def result(self, steps: int, final_theta: np.ndarray) -> dict[str, Any]:
        segments = [self._judge(s) for s in self.segments]
        judged = [s for s in segments if s["memory_flat"] is not None]
        worst = max(judged, key=lambda s: max(s["rss_growth_bytes"], s["rss_peak_growth_bytes"]),
                    default=None)  # fmt: skip
        seconds = sum(s["wall_time_s"] for s in segments)
        return {
            "steps": steps,
            "wall_time_s": seconds,
            "us_per_step": seconds / steps * 1e6,
            **{key: None if worst is None else worst[key] for key in _WORST_SEGMENT_KEYS},
            "rss_samples": self.samples,
            "max_abs_theta": float(np.abs(final_theta).max()),
            "max_abs_theta_sampled": self.max_abs_theta,
            "finite": bool(np.isfinite(final_theta).all()),
            "memory_flat": bool(judged) and all(s["memory_flat"] for s in judged),
            "segments": segments,
        }

    def _judge(self, segment: dict[str, Any]) -> dict[str, Any]:
        start, peak = segment["rss_start_bytes"], segment["rss_max_bytes"]
        out = {k: v for k, v in segment.items() if k != "rss_max_bytes"}
        if start is None:
            return out | {"rss_growth_bytes": None, "rss_peak_growth_bytes": None,
                          "memory_flat": None}  # fmt: skip
        growth, peak_growth = segment["rss_end_bytes"] - start, peak - start
        flat = max(growth, peak_growth) <= self.settings.max_growth_bytes
        return out | {"rss_growth_bytes": growth, "rss_peak_growth_bytes": peak_growth,
                      "memory_flat": flat}  # fmt: skip


#: The memory figures of a run are those of its segment (process) that grew most.
_WORST_SEGMENT_KEYS = ("rss_start_bytes", "rss_end_bytes", "rss_growth_bytes",
                       "rss_peak_growth_bytes")  # fmt: skip
#: What a results file measures of the machine rather than computes: a run stopped and
#: resumed gives the same file but for these (and the metadata's clock time).
MEASURED_KEYS = ("wall_time_s", "us_per_step", *_WORST_SEGMENT_KEYS, "segments", "memory_flat")
