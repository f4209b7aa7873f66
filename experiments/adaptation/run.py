"""The adaptation study's runs: a panel of learners on the same robots, wood then suspended,
each robot's convergence against the truth at its visits; the α selection, the reported run."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from experiments.adaptation.analysis import (
    SELECTION_CRITERION,
    learner_results,
    member_key,
    member_record,
    select_settings,
)
from experiments.adaptation.panel import LearnerPanel, Member, panel_factory
from experiments.adaptation.settings import (
    PUBLISHED_MU,
    PUBLISHED_TAU,
    TUNED_RHO_MAX,
    AdaptationSettings,
)
from experiments.common.convergence import convergence_step, relative_error, stop_truths
from experiments.common.files import command_line, write_run_outputs
from experiments.common.selection import selection_record
from experiments.common.stats import median_ci
from experiments.common.stream import StreamObserver, StreamStep, record_stream, settings_record
from experiments.fig1.run import phase_spans
from horde.robot.encoding import FIG1_STATE, N_SEED_STATES, STOP
from horde.robot.truth import visit_means
from horde.robot.wheel import WheelState

#: the two phases' names: wood from θ = 0, then suspended
PHASES = ("from_scratch", "after_change")

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
_Q_INDEX = STOP * N_SEED_STATES + FIG1_STATE  # θ's entry for Q((level 7, STOP), STOP)


class PanelObserver(StreamObserver):
    """Every member's Q((level 7, STOP), STOP) at every step, (T, K, B)."""

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        self.q: FloatArray = np.zeros((0, 0, 0))
        self._shape = (total_steps, batch_size)

    def on_step(self, step: StreamStep) -> None:
        panel = step.demons.learner
        if not isinstance(panel, LearnerPanel):
            raise TypeError(f"the stream's learner must be a LearnerPanel; got {type(panel)}")
        if self.q.size == 0:
            self.q = np.zeros((self._shape[0], len(panel.members), self._shape[1]))
        for k in range(len(panel.members)):
            self.q[step.t, k] = panel.member_theta(k)[:, _Q_INDEX]


def run_panel(
    settings: AdaptationSettings,
    members: Sequence[Member],
    labels: Sequence[str],
    seed: int,
    n_robots: int,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run the members on ``n_robots`` robots of stream ``seed``: the per-robot table (member ×
    phase × robot; convergence step −1 if censored; ``learner`` is the member's label) and the
    error curves (member × phase × kept step: the median relative error over the robots, its
    95 % interval, the share outside)."""
    if len(labels) != len(members):
        raise ValueError(f"labels must name every member; got {len(labels)} for {len(members)}")
    observer = PanelObserver()
    rec = record_stream(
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
    # a live cut: ROTATE (ρ = 0) right after a STOP while the wheel still turns (γ = 1), where
    # the λ = 1 return still running is cut and bootstraps from the demon's own Q instead
    last_action = np.vstack([np.full((1, n_robots), -1), rec.action[:-1]])
    last_reading = np.vstack([np.zeros((1, n_robots), np.int64), rec.ticks[:-1]])
    live_cut = (rec.action != STOP) & (last_action == STOP) & (last_reading != 0)
    truth_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(5)[4])
    rows: list[pd.DataFrame] = []
    curves: list[pd.DataFrame] = []
    for label, (surface, start, stop) in zip(PHASES, phase_spans(settings.phases()), strict=True):
        window = slice(start, stop)
        t_idx, robots = np.nonzero((rec.action[window] == STOP) & (rec.state[window] == FIG1_STATE))
        states = WheelState(*(f[t_idx, robots] for f in rec.before(window)))
        k = stop_truths(surface, states, settings.wheel(), truth_rng)
        truth, visits = visit_means(k, robots, n_robots)
        for m, (member, name) in enumerate(zip(members, labels, strict=True)):
            q = observer.q[start:stop, m]
            err = relative_error(q, truth[None])
            robot_rows = _robot_rows(settings, name, member.alpha, label, err, q[-1], truth,
                                     visits)  # fmt: skip
            rows.append(robot_rows.assign(
                member=member_key(member),
                mu=np.nan if member.mu is None else member.mu,
                alpha_max=np.nan if member.alpha_max is None else member.alpha_max,
                rho_max=np.nan if member.rho_max is None else member.rho_max,
                **_exits(settings, err, live_cut[start:stop], q)))  # fmt: skip
            curves.append(_curve_rows(settings, name, member.alpha, label, err))
    return pd.concat(rows, ignore_index=True), pd.concat(curves, ignore_index=True)


def _robot_rows(settings: AdaptationSettings, name: str, alpha: float, phase: str,
                err: FloatArray, final_q: FloatArray, truth: FloatArray,
                visits: IntArray) -> pd.DataFrame:  # fmt: skip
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
    """Per robot, why the prediction leaves the band: the exits (inside at t − 1, outside at
    t), those with a live cut at t or t + 1, the share of all steps with one (the base rate),
    and the swing, the mean (max − min) within the last ``swing_periods`` task periods."""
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


def study(settings: AdaptationSettings) -> tuple[dict[str, Any], dict[str, Any]]:
    """Select every learner's setting on the selection seed, run the reported seed; returns
    the ``"adaptation"`` results and the tables to write, by file name."""
    grid = list(dict.fromkeys(m for name in settings.learners for m in settings.grid(name)))
    (selection_seed,) = settings.selection_seeds
    selection_rows, _ = run_panel(settings, grid, [m.kind for m in grid], selection_seed,
                                  settings.selection_robots)  # fmt: skip
    selection = select_settings(selection_rows, settings)
    chosen: dict[str, Member] = selection["chosen"]
    report_rows, curves = run_panel(settings, list(chosen.values()), list(chosen), settings.seed,
                                    settings.n_seeds)  # fmt: skip
    results = learner_results(report_rows, settings)
    results["selection"] = selection_record(
        settings.selection_seeds,
        _selection_grid(settings),
        SELECTION_CRITERION,
        {f"{name}.{k}": v for name, m in chosen.items() for k, v in member_record(m).items()
         if f"{name}.{k}" in _selection_grid(settings)},
        fixed=FIXED,
        reported_seeds=[settings.seed],
    )  # fmt: skip
    results |= {
        "reported_seeds": [settings.seed],
        "selection_robots": settings.selection_robots,
        "selection_table": selection["table"],
        "seed": settings.seed,
        "band": settings.band,
        "horizon_after_change_steps": settings.suspended_steps,
        "horizon_from_scratch_steps": settings.wood_steps,
        "control_period_s": settings.wheel().control_period_s,
        "settings": settings_record(settings),
    }
    tables = {"per_seed.csv": report_rows, "selection.csv.gz": selection_rows,
              "error_curves.csv": curves}  # fmt: skip
    return results, tables


#: the settings not chosen by this study, and where each comes from
_MAHMOOD = "the value Mahmood, Sutton, Degris & Pilarski (2012) recommend"
FIXED = {
    "autostep.mu": f"{PUBLISHED_MU:g}, {_MAHMOOD}",
    "autostep.tau": f"{PUBLISHED_TAU:g}, {_MAHMOOD}",
    "autostep.alpha_max": "none (the published Autostep has no ceiling)",
    "autostep_tuned.tau": f"{PUBLISHED_TAU:g}, {_MAHMOOD}",
    "autostep_tuned.rho_max": f"{TUNED_RHO_MAX:g}, Retrace's truncation c = λ min(1, ρ) (Munos"
    ", Stepleton, Harutyunyan & Bellemare 2016; issue 19)",
    "lam": "1, Fig. 1's demon (seed paper)",
    "eta": "0, moot at λ = 1",
    "band": "0.05, the issue's (issue 11) convergence band",
    "wood_steps, suspended_steps": "30000 each, the budget",
}


def _selection_grid(settings: AdaptationSettings) -> dict[str, list[Any]]:
    """The grid of every chosen setting, by ``learner.setting``."""
    grid: dict[str, list[Any]] = {}
    for name in settings.learners:
        grid[f"{name}.alpha"] = list(settings.alphas)  # Autostep: α₀
    if "autostep_tuned" in settings.learners:
        grid["autostep_tuned.mu"] = list(settings.autostep_mus)
        grid["autostep_tuned.alpha_max"] = list(settings.autostep_ceilings)
    return grid


def main(settings: AdaptationSettings) -> Path:
    results, tables = study(settings)
    seeds = [settings.seed, *settings.selection_seeds]
    formats = {"error_curves.csv": "%.4g"}
    written = write_run_outputs(settings, "adaptation", results, tables, seed=seeds,
                                float_formats=formats, list_files=False)  # fmt: skip
    for name, r in results["learners"].items():
        a, s = r["after_change"], r["from_scratch"]
        ci = r.get("speedup_after_change_ci95") or [1.0, 1.0]
        print(f"{name:<15} α={r['alpha']:<7g} μ={r['mu']} α_max={r['alpha_max']} after: "
              f"{a['n_converged']}/{a['n_seeds']}, restricted mean "
              f"{a['restricted_mean_steps']:.0f}; from scratch: {s['n_converged']}/"
              f"{s['n_seeds']}; ×{r['speedup_after_change']:.2f} "
              f"[{ci[0]:.2f}, {ci[1]:.2f}]")  # fmt: skip
    print("wrote " + ", ".join(map(str, written)))
    return written[-1]


def console(args: list[str] | None = None) -> None:
    """``python -m experiments.adaptation``: parse the command line (``args``) and run."""
    main(command_line(AdaptationSettings, "python -m experiments.adaptation", args))
