"""The adaptation study's runs: a panel of learners on B robots through wood, then suspended,
each learner's per-robot convergence against the physical truth; the α selection, then the
report run, and the files they write."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from experiments.adaptation.analysis import learner_results, select_alphas
from experiments.adaptation.panel import LearnerPanel, Member, panel_factory
from experiments.adaptation.settings import AdaptationSettings
from experiments.common.convergence import convergence_step, relative_error, stop_truths
from experiments.common.files import write_run_outputs
from experiments.common.settings import settings_record
from experiments.common.stats import median_ci
from experiments.common.stream import StreamObserver, StreamStep, run_stream
from horde.robot.encoding import FIG1_STATE, N_SEED_STATES, STOP
from horde.robot.truth import visit_means
from horde.robot.wheel import WheelState

__all__ = ["PHASES", "PanelObserver", "main", "members_for", "run_panel", "study"]

PHASES = ("from_scratch", "after_change")
"""the two phases' names: wood from θ = 0, then suspended"""

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
_Q_INDEX = STOP * N_SEED_STATES + FIG1_STATE  # θ's entry for Q((level 7, STOP), STOP)


class PanelObserver(StreamObserver):
    """Keeps every member's Q((level 7, STOP), STOP) at every step, (T, K, B), the wheel's
    physical state before each STOP-visit to that state (the visits the truth is taken over),
    and the live cuts, (T, B).

    A live cut at step t: the behaviour takes ROTATE (ρ_t = 0 for π = STOP) right after a STOP
    while the wheel still turns (reading_t ≠ 0, so γ_t = 1): a return still running is cut
    there, and the λ = 1 target of every earlier visit of that run bootstraps from the demon's
    own Q(s_t, STOP) instead of its outcome (the off-policy failure the issue names).
    """

    def __init__(self) -> None:
        self.q: FloatArray = np.zeros((0, 0, 0))
        self.live_cut: NDArray[np.bool_] = np.zeros((0, 0), bool)
        self._visits: list[tuple[int, IntArray, WheelState]] = []

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        self.q = np.zeros((0, 0, 0))
        self.live_cut = np.zeros((total_steps, batch_size), bool)
        self._total, self._batch = total_steps, batch_size
        self._visits = []
        self._last_action = np.full(batch_size, -1, np.int64)
        self._last_reading = np.zeros(batch_size, np.int64)

    def on_step(self, step: StreamStep) -> None:
        panel = step.demons.learner
        if not isinstance(panel, LearnerPanel):
            raise TypeError(f"the stream's learner must be a LearnerPanel; got {type(panel)}")
        if self.q.size == 0:
            self.q = np.zeros((self._total, len(panel.members), self._batch))
        for k in range(len(panel.members)):
            self.q[step.t, k] = panel.member_theta(k)[:, _Q_INDEX]
        hit = np.nonzero((step.action == STOP) & (step.state == FIG1_STATE))[0]
        if hit.size:
            before = WheelState(*(np.array(f[hit]) for f in step.before))
            self._visits.append((step.t, hit, before))
        self.live_cut[step.t] = (
            (step.action != STOP) & (self._last_action == STOP) & (self._last_reading != 0)
        )
        self._last_action = step.action.copy()
        self._last_reading = step.reading.copy()

    def visits(self, start: int, stop: int) -> tuple[IntArray, WheelState]:
        """The robots and wheel states of the STOP-visits in steps [start, stop)."""
        kept = [v for v in self._visits if start <= v[0] < stop]
        if not kept:
            return np.zeros(0, np.int64), WheelState(*(np.zeros(0) for _ in range(3)))
        robots = np.concatenate([v[1] for v in kept])
        states = WheelState(*(np.concatenate([v[2][i] for v in kept]) for i in range(3)))
        return robots, states


def run_panel(
    settings: AdaptationSettings, members: Sequence[Member], seed: int, n_robots: int
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run the members on ``n_robots`` robots of stream ``seed``.

    Returns the tidy per-robot table (one row per member × phase × robot: convergence step,
    −1 if censored; first entry into the band; the share of steps outside the band after it;
    final and signed final error; the truth and its visits) and the error curves (one row per
    member × phase × kept step: median relative error over robots, its 95 % interval, and the
    share of robots outside the band).
    """
    observer = PanelObserver()
    run_stream(
        settings.behaviour(),
        settings.phases(),
        n_robots,
        seed,
        settings.demon(),
        settings.wheel(),
        settings.task(),
        learner=panel_factory(members),
        observers=[observer],
    )
    truth_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(5)[4])
    rows: list[pd.DataFrame] = []
    curves: list[pd.DataFrame] = []
    start = 0
    for label, phase in zip(PHASES, settings.phases(), strict=True):
        stop = start + phase.steps
        robots, states = observer.visits(start, stop)
        k = stop_truths(phase.surface, states, settings.wheel(), truth_rng)
        truth, visits = visit_means(k, robots, n_robots)
        for m, (name, alpha) in enumerate(members):
            q = observer.q[start:stop, m]
            err = relative_error(q, truth[None])
            robot_rows = _robot_rows(settings, name, alpha, label, err, q[-1], truth, visits)
            rows.append(
                robot_rows.assign(**_exits(settings, err, observer.live_cut[start:stop], q))
            )
            curves.append(_curve_rows(settings, name, alpha, label, err))
        start = stop
    return pd.concat(rows, ignore_index=True), pd.concat(curves, ignore_index=True)


def _robot_rows(
    settings: AdaptationSettings,
    name: str,
    alpha: float,
    phase: str,
    err: FloatArray,
    final_q: FloatArray,
    truth: FloatArray,
    visits: IntArray,
) -> pd.DataFrame:
    inside = err <= settings.band
    ever = inside.any(axis=0)
    first = np.where(ever, np.argmax(inside, axis=0), -1)
    n_t = err.shape[0]
    after_first = np.arange(n_t)[:, None] >= first[None, :]
    outside_share = np.where(
        ever, (~inside & after_first).sum(axis=0) / np.maximum(n_t - first, 1), np.nan
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        signed = (final_q - truth) / truth
    return pd.DataFrame(
        {
            "learner": name,
            "alpha": alpha,
            "phase": phase,
            "robot": np.arange(err.shape[1]),
            "convergence_step": convergence_step(err, settings.band, settings.min_hold_steps),
            "first_entry_step": first,
            "outside_share_after_entry": outside_share,
            "final_error": err[-1],
            "signed_final_error": signed,
            "truth": truth,
            "visits": visits,
        }
    )


def _exits(
    settings: AdaptationSettings, err: FloatArray, live_cut: NDArray[np.bool_], q: FloatArray
) -> dict[str, Any]:
    """Per robot, why the prediction leaves the band once in it.

    * the exits from the band (inside at t − 1, outside at t), and how many come with a live
      cut at t or t + 1 (the update of step t bootstraps from the state of step t + 1), with
      the share of all steps that do (the base rate);
    * the swing: the mean over the phase's last ``swing_periods`` task periods of
      (max − min) of the prediction within the period, relative to the truth; a λ = 1 demon
      of an aliased state visited n times in a row moves its interim target within the run.
    """
    inside = err <= settings.band
    exits = inside[:-1] & ~inside[1:]  # row r: exit at t = r + 1
    cut_next = np.vstack([live_cut[2:], np.zeros((1, live_cut.shape[1]), bool)])
    near_cut = live_cut[1:] | cut_next
    period = settings.task().period_steps
    n_periods = min(settings.swing_periods, q.shape[0] // period)
    last = q[q.shape[0] - n_periods * period :].reshape(n_periods, period, -1)
    swing = (last.max(axis=1) - last.min(axis=1)).mean(axis=0)
    return {
        "band_exits": exits.sum(axis=0),
        "band_exits_at_live_cut": (exits & near_cut).sum(axis=0),
        "steps_at_live_cut_share": near_cut.mean(axis=0),
        "swing_steps": swing,
    }


def _curve_rows(
    settings: AdaptationSettings, name: str, alpha: float, phase: str, err: FloatArray
) -> pd.DataFrame:
    every = settings.curve_every
    kept = err[::every]
    med, lo, hi = median_ci(kept)
    return pd.DataFrame(
        {
            "learner": name,
            "alpha": alpha,
            "phase": phase,
            "t": np.arange(0, err.shape[0], every),
            "median": med,
            "lo": lo,
            "hi": hi,
            "outside_share": (~(kept <= settings.band)).mean(axis=1),
        }
    )


def members_for(names: Sequence[str], alphas: Sequence[float]) -> list[Member]:
    """Every (learner, α) pair of the grid, in order."""
    return [(n, float(a)) for n in names for a in alphas]


def study(settings: AdaptationSettings) -> tuple[dict[str, Any], dict[str, Any]]:
    """Select each learner's α on the selection seed, run the report seed; returns the
    ``"adaptation"`` results and the tables to write, by file name."""
    selection_rows, _ = run_panel(
        settings,
        members_for(settings.learners, settings.alphas),
        settings.selection_seed,
        settings.selection_robots,
    )
    selection = select_alphas(selection_rows, settings)
    chosen = [(name, selection["chosen"][name]) for name in settings.learners]
    report_rows, curves = run_panel(settings, chosen, settings.seed, settings.n_seeds)
    results = learner_results(report_rows, settings)
    results["selection"] = {
        "seed": settings.selection_seed,
        "n_robots": settings.selection_robots,
        "alphas": list(settings.alphas),
        "chosen": selection["chosen"],
        "table": selection["table"],
    }
    results["seed"] = settings.seed
    results["band"] = settings.band
    results["horizon_after_change_steps"] = settings.suspended_steps
    results["horizon_from_scratch_steps"] = settings.wood_steps
    results["control_period_s"] = settings.wheel().control_period_s
    results["settings"] = settings_record(settings)
    tables = {"per_seed.csv": report_rows, "selection.csv.gz": selection_rows,
              "error_curves.csv": curves}  # fmt: skip
    return results, tables


def main(settings: AdaptationSettings) -> Path:
    started = time.perf_counter()
    results, tables = study(settings)
    written = write_run_outputs(
        settings,
        "adaptation",
        results,
        tables,
        seed=[settings.seed, settings.selection_seed],
        float_formats={"error_curves.csv": "%.4g"},
        list_files=False,
    )
    print_summary(results)
    print(
        f"adaptation: {time.perf_counter() - started:.0f} s; wrote " + ", ".join(map(str, written))
    )
    return written[-1]


def _fmt(x: float | None, spec: str) -> str:
    return "—" if x is None else format(x, spec)


def print_summary(results: dict[str, Any]) -> None:
    """One line per learner: α, converged/n and mean steps after the change, the restricted
    mean, from scratch, final error, speed-up against GQ(λ)."""
    for name, r in results["learners"].items():
        a, s = r["after_change"], r["from_scratch"]
        print(
            f"{name:<12} α={r['alpha']:<7g} after: {a['n_converged']}/{a['n_seeds']} "
            f"mean {_fmt(a['convergence_steps_mean'], '.0f')} "
            f"restricted {_fmt(a['restricted_mean_steps'], '.0f')}  "
            f"scratch: {s['n_converged']}/{s['n_seeds']} "
            f"mean {_fmt(s['convergence_steps_mean'], '.0f')}  "
            f"final error {_fmt(r['final_relative_error'], '.2%')}  "
            f"speed-up {_fmt(r['speedup_after_change'], '.2f')}"
        )
