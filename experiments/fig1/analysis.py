"""Fig. 1's analysis: the convergence criterion applied to each phase
(:func:`experiments.common.convergence.converged_at`), the truth at the plotted state's visits."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from experiments.common.convergence import converged_at
from experiments.common.stats import t_half_width
from experiments.common.stream import StreamRecord
from experiments.fig1.settings import AGREEMENT, Fig1Settings
from horde.robot.encoding import FIG1_LEVEL, FIG1_MODE, FIG1_STATE, STOP
from horde.robot.truth import empirical_stopping_steps, visit_means
from horde.robot.wheel import WheelState

__all__ = ["PhaseResult", "phase_result", "plotted_state_truth"]


def plotted_state_truth(
    rec: StreamRecord, surface: str, start: int, end: int, settings: Fig1Settings
) -> tuple[np.ndarray, np.ndarray, dict[int, int]]:
    """Per robot: the mean true stopping steps over its visits to the plotted state in
    [start, end) at which it took STOP, and the number of those visits; and over all robots,
    how many visits had each number of steps left.

    Each visit's wheel is restored in the simulator and STOP is held until the reading is 0.
    """
    sl = slice(start, end)
    hit = (rec.level[sl] == FIG1_LEVEL) & (rec.mode[sl] == FIG1_MODE) & (rec.action[sl] == STOP)
    t_idx, robot = np.nonzero(hit)
    before = rec.before(sl)
    batch_size = rec.level.shape[1]
    if t_idx.shape[0] == 0:
        return np.full(batch_size, np.nan), np.zeros(batch_size, dtype=np.int64), {}
    measured = empirical_stopping_steps(
        surface,
        WheelState(*(f[t_idx, robot] for f in before)),
        n_seeds=t_idx.shape[0],
        noise=settings.encoder_noise,
        control_period=settings.wheel().control_period_s,
        seed=settings.seed,
    )
    steps = np.asarray(measured.counts, dtype=np.float64)
    means, n = visit_means(steps, robot, batch_size)
    values, counts = np.unique(steps.astype(np.int64), return_counts=True)
    histogram = {int(v): int(c) for v, c in zip(values, counts, strict=True)}
    return means, n, histogram


@dataclass(frozen=True)
class PhaseResult:
    """One surface's converged prediction and truths, per robot and summarised."""

    surface: str
    start: int
    end: int
    converged_step: int | None
    predicted: np.ndarray
    empirical: np.ndarray
    visits: np.ndarray
    full_speed_steps: float
    visit_steps: dict[int, int]
    window_start: int

    def summary(self) -> dict[str, Any]:
        """The phase's numbers for results.json (booleans and numbers only)."""
        n = self.predicted.shape[0]
        mean = float(self.predicted.mean())
        half = t_half_width(self.predicted)
        empirical = float(np.nanmean(self.empirical))
        rel = mean / empirical - 1.0
        return {
            "predicted_steps": round(mean, 4),
            "predicted_ci95": round(half, 4),
            "empirical_steps": round(empirical, 4),
            "full_speed_steps": round(self.full_speed_steps, 4),
            "relative_error": round(rel, 4),
            "relative_error_vs_full_speed": round(mean / self.full_speed_steps - 1.0, 4),
            "agrees": bool(abs(rel) <= AGREEMENT),
            "n_seeds": n,
            "visits_per_seed": round(float(self.visits.mean()), 1),
            "converged": self.converged_step is not None,
            "converged_step": self.converged_step,
            "converged_after_steps": (
                None if self.converged_step is None else self.converged_step - self.start
            ),
            "phase_steps": self.end - self.start,
            "comparison_window": [self.window_start, self.end],
            "visit_steps_share": {
                str(k): round(c / sum(self.visit_steps.values()), 4)
                for k, c in self.visit_steps.items()
            },
        }


def phase_result(
    rec: StreamRecord, surface: str, start: int, end: int, settings: Fig1Settings
) -> PhaseResult:
    """Apply the convergence criterion to one phase and measure its truths.

    The prediction and the empirical truth are both taken over the phase's last window,
    [end − window_steps, end), which the criterion never places before convergence.
    """
    prediction = rec.stop_values[start:end, :, FIG1_STATE]
    local = converged_at(prediction.mean(axis=1), settings.window_steps, settings.tolerance)
    converged = None if local is None else start + local
    window_start = end - settings.window_steps
    empirical, visits, histogram = plotted_state_truth(rec, surface, window_start, end, settings)
    full = empirical_stopping_steps(
        surface,
        n_seeds=settings.n_seeds,
        noise=settings.encoder_noise,
        control_period=settings.wheel().control_period_s,
        seed=settings.seed,
    )
    return PhaseResult(
        surface=surface,
        start=start,
        end=end,
        converged_step=converged,
        predicted=prediction[-settings.window_steps :].mean(axis=0),
        empirical=empirical,
        visits=visits,
        full_speed_steps=full.mean,
        visit_steps=histogram,
        window_start=window_start,
    )
