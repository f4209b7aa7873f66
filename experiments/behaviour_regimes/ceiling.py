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

from experiments.common.stream import Phase
from experiments.many_questions.analysis import truth_spread, window_errors
from experiments.many_questions.questions import WheelObservation, WheelTiles, build_questions
from experiments.many_questions.run import HordeObserver, learn
from experiments.many_questions.settings import ManyQuestionsSettings
from experiments.many_questions.truths import ground_truths

FloatArray = NDArray[np.float64]
#: decimal places of each stored NRMSE (least squares' last bits depend on the CPU)
DECIMALS = 6


@dataclass(frozen=True)
class CeilingRunSettings:
    """One stream's ceiling: many questions' ``questions`` at one ε, and the fitting steps."""

    questions: ManyQuestionsSettings
    fit_every: int

    def __post_init__(self) -> None:
        if not isinstance(self.fit_every, int) or self.fit_every < 1:
            raise ValueError(f"fit_every must be an int >= 1; got {self.fit_every!r}")


def phase_windows(phases: Sequence[Phase], width: int) -> list[tuple[int, int]]:
    """Each phase's last window of ``width`` steps, [start, end)."""
    ends = np.cumsum([p.steps for p in phases])
    return [(int(e) - width, int(e)) for e in ends]


class CeilingObserver(HordeObserver):
    """Keeps the study's visits (t mod ``truth_every`` = 0), every ``fit_every``-th step of each
    phase's last window beside them, and every visit's observation."""

    def __init__(self, *args: Any, windows: Sequence[tuple[int, int]], fit_every: int) -> None:
        super().__init__(*args)
        self.windows, self.fit_every = list(windows), fit_every
        self.observations: list[WheelObservation] = []

    def is_visit(self, t: int) -> bool:
        in_window = any(lo <= t < hi for lo, hi in self.windows)
        return super().is_visit(t) or (in_window and t % self.fit_every == 0)

    def answers(self, observation: WheelObservation) -> FloatArray:
        self.observations.append(observation)
        return super().answers(observation) if self.hordes else np.zeros(0)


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


def fitted_nrmse(
    x_fit: FloatArray,
    y_fit: FloatArray,
    x_scored: FloatArray,
    y_scored: FloatArray,
    spread: FloatArray,
    size: FloatArray,
) -> FloatArray:
    """Per column of the (V, D) truths ``y_*``: the NRMSE on the scored rows of the least-squares
    answer fit on the fitting rows (module docstring), rounded to :data:`DECIMALS` places."""
    if x_fit.shape[0] != y_fit.shape[0] or x_scored.shape[0] != y_scored.shape[0]:
        raise ValueError(
            f"features and truths must have one row per visit; got {x_fit.shape}, "
            f"{y_fit.shape}, {x_scored.shape}, {y_scored.shape}"
        )
    if x_fit.shape[0] < 1 or x_scored.shape[0] < 1:
        raise ValueError(f"no fitting or scored visit: {x_fit.shape[0]}, {x_scored.shape[0]}")
    theta = np.linalg.lstsq(x_fit, y_fit, rcond=None)[0]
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
    truth = ground_truths(visits, specs, mq, seed)[0]
    mode_steps = max(mq.task.rotate_steps, mq.task.stop_steps)
    features = {clock: WheelTiles(mq.tiles, mode_steps, clock=clock) for clock in (False, True)}
    # one fit per (π, features): its questions differ only in their truths
    groups: dict[str, tuple[bool, list[int]]] = {}
    for d, spec in enumerate(specs):
        groups.setdefault(spec.policy, (spec.policy in ("task", "b"), []))[1].append(d)
    answer_rows = [
        answer_features(observations, features[clock], questions[members[0]].policy)
        for clock, members in groups.values()
    ]
    scored = visits.t % mq.truth_every == 0
    ends = np.cumsum([p.steps for p in phases])
    end_nrmse, by_phase, counts = {}, {}, {}
    for i, (phase, (lo, hi)) in enumerate(zip(phases, windows, strict=True)):
        in_phase = scored & (visits.t >= ends[i] - phase.steps) & (visits.t < ends[i])
        spread, size = truth_spread(truth[in_phase])
        window = (visits.t >= lo) & (visits.t < hi)
        fit_rows, scored_rows = np.flatnonzero(window & ~scored), np.flatnonzero(window & scored)
        nrmse = np.empty(len(specs))
        for (_, members), x in zip(groups.values(), answer_rows, strict=True):
            cols = np.array(members, dtype=np.intp)
            nrmse[cols] = fitted_nrmse(
                x[fit_rows], truth[np.ix_(fit_rows, cols)], x[scored_rows],
                truth[np.ix_(scored_rows, cols)], spread[cols], size[cols],
            )  # fmt: skip
        end_nrmse[phase.surface] = [v if np.isfinite(v) else None for v in nrmse.tolist()]
        by_phase[phase.surface] = float(np.mean(nrmse <= mq.tolerance))
        counts[phase.surface] = {"fitting": int(fit_rows.size), "scored": int(scored_rows.size)}
    return {
        "epsilon": mq.epsilon,
        "fraction_within_10pct": min(by_phase.values()),
        "by_phase": by_phase,
        "visits": counts,
        "end_nrmse": end_nrmse,
    }
