r"""The features' ceiling: how many questions one fixed linear answer in the horde's own features
gets within 10% at the end of each phase, scored on the very visits the learners are scored on.

The learners of :mod:`.study` answer V^π(s) = Σ_a π(a|s) θᵀφ(s, a) with many questions' tile
features φ. Whether a share below the issue's bar is the learners' fault or the features' is
read off a least-squares answer that sees the truths. In the last ``window_steps`` of each
phase, every ``fit_every``-th step that is not a scored visit (a scored visit is a step with
t mod ``truth_every`` = 0, as in the study) is a *fitting* step, whose truth is rolled out
exactly as at the scored visits (:func:`~experiments.many_questions.truths.ground_truths`).
Per question q and phase,

    θ*_q = argmin_θ Σ_{t fitting} (φ̄_π(s_t)ᵀθ − G_q(t))²,   φ̄_π(s) = Σ_a π(a|s) φ(s, a)

(``numpy.linalg.lstsq``, the minimum-norm solution), and the question's ceiling is the NRMSE of
φ̄_πᵀθ*_q on the scored visits, against the phase's σ of the truth, as
:func:`~experiments.many_questions.analysis.window_errors` scores a learner. A ceiling share
near 1 says that the features can carry the answers, so a learner far below it falls short by
its learning; a ceiling share far below the bar would say that no linear learner on these
features can reach it. The fitted answer has seen truths that no learner sees, and it is fixed
over the window where a learner's moves: it is a yardstick, not a learner.

The same fit is scored a second time on the task's path alone: the scored visits with no
off-task action (a_s ≠ m_s, the command was not the desired mode's) in the last
``off_task_steps`` steps. The states that an exploratory action makes (the wheel spinning in
STOP mode, a STOP at full speed in ROTATE mode) are a few of the visits, but the fit has few
rows like them and their answers differ most; the two scores say how much of a shortfall lies
there.

Least squares goes through LAPACK and BLAS, whose last bits depend on the CPU: each NRMSE is
stored rounded to :data:`DECIMALS` decimal places (the precision the computation guarantees,
with room to spare; an exact fit's 1e-16 becomes 0), and the shares are counted from the
stored values.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from experiments.common.stream import Phase, StreamStep
from experiments.many_questions.analysis import truth_spread, window_errors
from experiments.many_questions.questions import (
    WheelObservation,
    WheelTiles,
    build_questions,
    uses_clock,
    wheel_features,
)
from experiments.many_questions.run import HordeObserver, learn
from experiments.many_questions.settings import ManyQuestionsSettings
from experiments.many_questions.truths import ground_truths

FloatArray = NDArray[np.float64]
#: decimal places of each stored NRMSE (least squares' last bits depend on the CPU)
DECIMALS = 6


@dataclass(frozen=True)
class CeilingRunSettings:
    """One stream's ceiling: many questions' ``questions`` at one ε, the fitting steps, and how
    long the wheel's state counts as off the task's path after an off-task action."""

    questions: ManyQuestionsSettings
    fit_every: int
    off_task_steps: int

    def __post_init__(self) -> None:
        for name in ("fit_every", "off_task_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an int >= 1; got {value!r}")


def phase_windows(phases: Sequence[Phase], width: int) -> list[tuple[int, int]]:
    """Each phase's last window of ``width`` steps, [start, end)."""
    ends = np.cumsum([p.steps for p in phases])
    return [(int(e) - width, int(e)) for e in ends]


class CeilingObserver(HordeObserver):
    """Keeps the study's visits (t mod ``truth_every`` = 0), every ``fit_every``-th step of each
    phase's last window beside them, every visit's observation, and at each visit t the steps
    since the last off-task action: t − max{s < t : a_s ≠ m_s} (the behaviour's command was not
    the desired mode's, an exploratory action as a rule), or t + 1 when there was none."""

    def __init__(self, *args: Any, windows: Sequence[tuple[int, int]], fit_every: int) -> None:
        super().__init__(*args)
        self.windows, self.fit_every = list(windows), fit_every
        self.observations: list[WheelObservation] = []
        self.since_off_task: list[int] = []
        self._t, self._last_off_task = 0, -1

    def is_visit(self, t: int) -> bool:
        in_window = any(lo <= t < hi for lo, hi in self.windows)
        return super().is_visit(t) or (in_window and t % self.fit_every == 0)

    def on_step(self, step: StreamStep) -> None:
        self._t = int(step.t)
        super().on_step(step)  # a visit at t is answered here, before a_t is known
        if int(step.action[0]) != int(step.mode[0]):
            self._last_off_task = self._t

    def answers(self, observation: WheelObservation) -> FloatArray:
        self.observations.append(observation)
        self.since_off_task.append(self._t - self._last_off_task)
        return super().answers(observation)


def answer_features(
    observations: Sequence[WheelObservation], features: WheelTiles, policy: Any
) -> FloatArray:
    """φ̄_π(s) = Σ_a π(a|s) φ(s, a) at each observation, (V, n_features)."""
    out = np.zeros((len(observations), features.n_features))
    for i, o in enumerate(observations):
        pi = policy.probabilities(o)
        active = features.state_indices(o)
        for a in range(features.n_actions):
            out[i, a * features.block + active] = pi[a]
    return out


def least_squares(x_fit: FloatArray, y_fit: FloatArray) -> FloatArray:
    """θ* = argmin_θ ‖x_fit θ − y_fit‖² per column of ``y_fit`` (the minimum-norm solution)."""
    if x_fit.shape[0] != y_fit.shape[0]:
        raise ValueError(
            f"features and truths must have one row per visit; got {x_fit.shape}, {y_fit.shape}"
        )
    if x_fit.shape[0] < 1:
        raise ValueError("no fitting visit")
    return np.asarray(np.linalg.lstsq(x_fit, y_fit, rcond=None)[0], dtype=np.float64)


def scored_nrmse(
    x_scored: FloatArray, theta: FloatArray, y_scored: FloatArray, spread: FloatArray,
    size: FloatArray,
) -> FloatArray:  # fmt: skip
    """Per column: the NRMSE of the answer x_scored θ on the scored rows (module docstring),
    rounded to :data:`DECIMALS` places."""
    if x_scored.shape[0] != y_scored.shape[0]:
        raise ValueError(
            f"features and truths must have one row per visit; got {x_scored.shape}, "
            f"{y_scored.shape}"
        )
    if x_scored.shape[0] < 1:
        raise ValueError("no scored visit")
    nrmse = window_errors(x_scored @ theta, y_scored, spread, size)[0]
    return np.array([round(float(v), DECIMALS) for v in nrmse])


def ceiling_one(settings: CeilingRunSettings, seed: int) -> dict[str, Any]:
    """One stream's ceiling per question and phase (a sweep's run)."""
    mq = settings.questions
    questions, specs = build_questions(mq)
    phases = [Phase("wood", mq.wood_steps), Phase("suspended", mq.suspended_steps)]
    windows = phase_windows(phases, mq.window_steps)
    observers: list[CeilingObserver] = []

    def observer(*args: Any) -> CeilingObserver:
        observers.append(CeilingObserver(*args, windows=windows, fit_every=settings.fit_every))
        return observers[-1]

    visits = learn(mq, seed, phases, [], observer_class=observer).visits
    observations = observers[0].observations
    off_path = np.array(observers[0].since_off_task) <= settings.off_task_steps
    truth = ground_truths(visits, specs, mq, seed)[0]
    features = {clock: wheel_features(mq, clock) for clock in (False, True)}
    # one fit per (π, features): its questions differ only in their truths
    groups: dict[str, tuple[bool, list[int]]] = {}
    for d, spec in enumerate(specs):
        groups.setdefault(spec.policy, (uses_clock(spec.policy), []))[1].append(d)
    answer_rows = [
        answer_features(observations, features[clock], questions[members[0]].policy)
        for clock, members in groups.values()
    ]
    scored = visits.t % mq.truth_every == 0
    ends = np.cumsum([p.steps for p in phases])
    end_nrmse: dict[str, Any] = {}
    on_path_nrmse: dict[str, Any] = {}
    by_phase, on_path, counts = {}, {}, {}
    for i, (phase, (lo, hi)) in enumerate(zip(phases, windows, strict=True)):
        in_phase = scored & (visits.t >= ends[i] - phase.steps) & (visits.t < ends[i])
        spread, size = truth_spread(truth[in_phase])
        window = (visits.t >= lo) & (visits.t < hi)
        fit_rows, scored_rows = np.flatnonzero(window & ~scored), np.flatnonzero(window & scored)
        path_rows = np.flatnonzero(window & scored & ~off_path)
        nrmse, path_nrmse = np.empty(len(specs)), np.full(len(specs), np.nan)
        for (_, members), x in zip(groups.values(), answer_rows, strict=True):
            cols = np.array(members, dtype=np.intp)
            theta = least_squares(x[fit_rows], truth[np.ix_(fit_rows, cols)])
            nrmse[cols] = scored_nrmse(
                x[scored_rows], theta, truth[np.ix_(scored_rows, cols)], spread[cols], size[cols]
            )
            if path_rows.size:
                path_nrmse[cols] = scored_nrmse(
                    x[path_rows], theta, truth[np.ix_(path_rows, cols)], spread[cols], size[cols]
                )
        end_nrmse[phase.surface] = [v if np.isfinite(v) else None for v in nrmse.tolist()]
        on_path_nrmse[phase.surface] = [v if np.isfinite(v) else None for v in path_nrmse.tolist()]
        by_phase[phase.surface] = float(np.mean(nrmse <= mq.tolerance))
        # no visit on the path (at a large ε every visit follows an exploratory action soon)
        on_path[phase.surface] = (
            float(np.mean(path_nrmse <= mq.tolerance)) if path_rows.size else None
        )
        counts[phase.surface] = {
            "fitting": int(fit_rows.size),
            "scored": int(scored_rows.size),
            "scored_off_task_path": int(scored_rows.size - path_rows.size),
        }
    shares_on_path = [v for v in on_path.values() if v is not None]
    return {
        "epsilon": mq.epsilon,
        "fraction_within_10pct": min(by_phase.values()),
        "by_phase": by_phase,
        "visits": counts,
        "end_nrmse": end_nrmse,
        "on_task_path": None
        if len(shares_on_path) < len(on_path)
        else {
            "fraction_within_10pct": min(shares_on_path),
            "by_phase": on_path,
            "end_nrmse": on_path_nrmse,
        },
    }
