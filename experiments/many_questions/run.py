"""Many questions on the wheel (``python -m experiments.many_questions [--help]``).

One robot follows the learned task behaviour on wood, then suspended
(:func:`~experiments.common.stream.run_stream`); a :class:`HordeObserver` steps a
:class:`horde.Horde` of every question of :mod:`.questions`, one step behind the stream (π = b
needs b(·|s_{t+1})), and keeps the visits whose truths :mod:`.truths` measures. GQ(λ)'s α is
chosen once on the selection seeds (:func:`select`); the reported horde then learns one stream
per reported seed, each scored against its own truths (:mod:`.analysis`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from experiments.common.files import command_line, write_csv
from experiments.common.selection import selection_record, selection_seeds
from experiments.common.stream import DemonSettings, Phase, StreamObserver, StreamStep, run_stream
from experiments.many_questions.analysis import (
    Scores,
    across_seeds,
    finite_or_none,
    score,
    summarise,
)
from experiments.many_questions.questions import (
    QuestionSpec,
    WheelObservation,
    build_questions,
    uses_clock,
    wheel_features,
)
from experiments.many_questions.settings import ManyQuestionsSettings
from experiments.many_questions.truths import Visits, ground_truths, task_behaviour
from horde.horde import Horde
from horde.learners.gq import GQLambda
from horde.provenance import atomic_write, atomic_write_json, run_metadata
from horde.questions import Policy
from horde.robot.behaviours import TaskQLearning
from horde.robot.wheel import ROTATE, STOP

FloatArray = NDArray[np.float64]


class HordeObserver(StreamObserver):
    """Steps the hordes (horde h answers the questions ``columns[h]``) from transition t at step
    t + 1 (the stream's last is not learned from), and keeps the visits."""

    def __init__(
        self,
        hordes: Sequence[Horde],
        columns: Sequence[NDArray[np.intp]],
        behaviour: TaskQLearning,
        truth_every: int,
        policies: Sequence[Policy],
    ) -> None:
        self.hordes, self.columns, self.policies = hordes, columns, policies
        self.behaviour, self.truth_every = behaviour, truth_every
        self.visits: Visits | None = None
        self.learn_seconds = 0.0

    def is_visit(self, t: int) -> bool:
        """Whether step t is a visit (its state kept for the truths): every
        ``truth_every``-th step."""
        return t % self.truth_every == 0

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        if batch_size != 1:
            raise ValueError(f"HordeObserver follows one robot; got batch_size {batch_size}")
        n = sum(self.is_visit(t) for t in range(total_steps))
        self.visits = Visits(
            t=np.zeros(n, np.int64), surface=[], wheel_speed=np.zeros(n), current=np.zeros(n),
            encoder_residual=np.zeros(n), reading=np.zeros(n, np.int64),
            level=np.zeros(n, np.int64), behaviour_q=np.zeros((n, *self.behaviour.q.shape[1:])),
            behaviour=np.zeros((n, 2)), prediction=np.zeros((n, len(self.policies))),
        )  # fmt: skip
        self._pending: tuple[WheelObservation, int, float] | None = None
        self._reading, self._current, self._clock, self._mode = 0, 0.0, 0, -1
        self._last_action = STOP
        self._q = self.behaviour.q[0].copy()
        self._n = 0

    def answering(self, h: int) -> bool:
        """Whether horde h answers (every horde here; a subclass may silence one)."""
        return True

    def answers(self, observation: WheelObservation) -> FloatArray:
        """V^π(s) = Σ_a π(a|s) Q(s, a) for every question, (D,); NaN for the questions of a
        horde that is not :meth:`answering`."""
        pi = np.array([policy.probabilities(observation) for policy in self.policies])
        pi = pi.reshape(len(self.policies), 2)  # (D, 2), also for no question
        q_stop = np.full(pi.shape[0], np.nan)
        q_rotate = np.full(pi.shape[0], np.nan)
        for h, (horde, cols) in enumerate(zip(self.hordes, self.columns, strict=True)):
            if self.answering(h):
                q_stop[cols] = horde.predict(observation, STOP)
                q_rotate[cols] = horde.predict(observation, ROTATE)
        return np.asarray(pi[:, STOP] * q_stop + pi[:, ROTATE] * q_rotate, dtype=np.float64)

    def step_hordes(
        self,
        observation: WheelObservation,
        action: int,
        b: float,
        next_observation: WheelObservation,
    ) -> None:
        """Every horde learns from the transition (s_t, a_t, s_{t+1}), a_t taken with b."""
        for horde in self.hordes:
            horde.step(observation, action, b, next_observation)

    def on_step(self, step: StreamStep) -> None:
        mode = int(step.mode[0])
        self._clock = self._clock + 1 if mode == self._mode else 0
        self._mode = mode
        observation = WheelObservation(
            self._reading, int(step.level[0]), mode, self._clock, self._current,
            self._last_action, step.probabilities[0].copy(),
        )  # fmt: skip
        start = time.perf_counter()
        if self._pending is not None:
            self.step_hordes(*self._pending, observation)
        self.learn_seconds += time.perf_counter() - start
        if self.is_visit(int(step.t)):
            v, i = self.visits, self._n
            assert v is not None, "on_start was not called"
            v.t[i] = step.t
            v.surface.append(step.surface)
            v.wheel_speed[i] = step.before.wheel_speed[0]
            v.current[i] = step.before.current[0]
            v.encoder_residual[i] = step.before.encoder_residual[0]
            v.reading[i], v.level[i] = self._reading, int(step.level[0])
            v.behaviour_q[i], v.behaviour[i] = self._q, observation.behaviour
            v.prediction[i] = self.answers(observation)
            self._n += 1
        self._pending = (observation, int(step.action[0]), float(step.behaviour_probability[0]))
        self._reading, self._current = int(step.reading[0]), float(step.current[0])
        self._last_action = int(step.action[0])
        self._q = self.behaviour.q[0].copy()


@dataclass(frozen=True)
class Learner:
    """One candidate setting of every demon's learner: α · (active features) and λ; the
    learner class (GQ(λ) unless told: any of Horde's ``learner``) and its η (the settings' η
    unless told)."""

    alpha_total: float
    lam: float
    learner: Callable[..., Any] = GQLambda
    eta: float | None = None


@dataclass
class Learned:
    """A stream's visits, with ``prediction`` (V, K·D): candidate k's answers in columns
    k·D..(k+1)·D; the features' sizes; and the seconds spent stepping the hordes."""

    visits: Visits
    n_features: dict[str, dict[str, int]]
    stream_seconds: float
    learn_seconds: float


def learn(
    settings: ManyQuestionsSettings,
    seed: int,
    phases: Sequence[Phase],
    learners: Sequence[Learner],
    observer_class: Callable[..., HordeObserver] = HordeObserver,
) -> Learned:
    """One stream (master ``seed``) with a horde per candidate in ``learners``, all learning
    from the same transitions (the behaviour does not depend on them), stepped by an
    ``observer_class`` (hordes 2k and 2k + 1 are candidate k's)."""
    started = time.perf_counter()
    questions, specs = build_questions(settings)
    task = settings.task
    hordes, columns = [], []
    n_features = {}
    for k, learner in enumerate(learners):
        for clock in (False, True):
            features = wheel_features(settings, clock)
            cols = np.array(
                [d for d, s in enumerate(specs) if uses_clock(s.policy) == clock], np.intp
            )
            columns.append(cols + k * len(specs))
            alpha = learner.alpha_total / features.n_active
            mine = [questions[d] for d in cols]
            eta = settings.eta if learner.eta is None else learner.eta
            # share_traces: one trace per (π, γ, λ) group, the grouped kernel (the same bits);
            # the bounded-trace learners share traces at η = 0 only, other classes never
            kind = learner.learner
            share = isinstance(kind, type) and issubclass(kind, GQLambda)
            share = share and (eta == 0.0 or kind is GQLambda)
            hordes.append(
                Horde(
                    features, mine, alpha=alpha, eta=eta, lam=learner.lam, learner=kind,
                    share_traces=share,
                )
            )  # fmt: skip
            n_features["task_clock" if clock else "speed_only"] = {
                "n_features": features.n_features,
                "n_active": features.n_active,
            }
    behaviour = task_behaviour(settings)
    policies = [q.policy for q in questions] * len(learners)
    observer = observer_class(hordes, columns, behaviour, settings.truth_every, policies)
    run_stream(
        behaviour, phases, 1, seed, DemonSettings(), settings.wheel, task, observers=[observer],
    )  # fmt: skip
    assert observer.visits is not None
    return Learned(
        observer.visits, n_features, time.perf_counter() - started, observer.learn_seconds
    )


def _scored(
    learned: Learned,
    k: int,
    specs: Sequence[QuestionSpec],
    truths: tuple[FloatArray, FloatArray],
    phases: Sequence[Phase],
    settings: ManyQuestionsSettings,
) -> Scores:
    """Candidate k's scores against the stream's truths."""
    v, n = learned.visits, len(specs)
    return score(v.t, v.prediction[:, k * n : (k + 1) * n], *truths, phases, settings)


SELECTION_CRITERION = (
    "on each selection seed, one stream of selection_wood_steps on wood then "
    "selection_suspended_steps suspended feeds a horde per (alpha_total, lam) of the grid; "
    "each candidate's score is the median over all questions of the NRMSE in the last window "
    "of a phase, the larger of the two phases' medians, averaged over the seeds; the lowest "
    "score wins, exact ties broken by the grid's order (alpha_total ascending within lam "
    "ascending); the fraction of questions within tolerance (10%) in the last window of a "
    "phase (the smaller of the two phases') is reported beside it, not used"
)


def select(settings: ManyQuestionsSettings) -> tuple[Learner, dict[str, Any]]:
    """The learner chosen by ``SELECTION_CRITERION`` on the selection seeds, and the
    candidates' scores (for ``results.json``): the score of candidate k is

        s_k = mean_seeds max_phase median_questions NRMSE(end of phase),

    continuous, so the values of the grid do not tie as the fraction within 10% can."""
    _, specs = build_questions(settings)
    seeds = selection_seeds(settings.n_selection_seeds)
    phases = [
        Phase("wood", settings.selection_wood_steps),
        Phase("suspended", settings.selection_suspended_steps),
    ]
    learners = [Learner(a, lam) for lam in settings.lam_grid for a in settings.alpha_total_grid]
    within = np.zeros((len(seeds), len(learners)))
    median = np.zeros((len(seeds), len(learners)))
    by_phase: list[list[dict[str, float | None]]] = [[] for _ in learners]
    for i, seed in enumerate(seeds):
        learned = learn(settings, seed, phases, learners)
        truths = ground_truths(learned.visits, specs, settings, seed)
        for k in range(len(learners)):
            summary = summarise(_scored(learned, k, specs, truths, phases, settings), specs,
                                phases, settings)  # fmt: skip
            within[i, k] = summary["fraction_within_10pct"]
            m = summary["median_nrmse"]
            median[i, k] = np.inf if m is None else m
            by_phase[k].append(
                {
                    f"{name}_{key}": v[key]
                    for name, v in summary["by_phase"].items()
                    for key in ("median_nrmse", "fraction_within_10pct")
                }
            )
    score_median, score_within = median.mean(axis=0), within.mean(axis=0)
    # the smallest worst-phase median NRMSE, then the grid's order
    best = min(range(len(learners)), key=lambda k: (score_median[k], k))
    candidates = [
        {
            "alpha_total": learner.alpha_total,
            "lam": learner.lam,
            "median_nrmse": finite_or_none(score_median[k]),
            "fraction_within_10pct": float(score_within[k]),
            "by_seed": by_phase[k],
        }
        for k, learner in enumerate(learners)
    ]
    return learners[best], {"seeds": seeds, "phases": {p.surface: p.steps for p in phases},
                            "candidates": candidates}  # fmt: skip


FIXED = {
    "epsilon": (
        "0.2, our choice, not tuned: it keeps the ratio rho = pi/b <= 2/epsilon = 10 for the "
        "deterministic targets, so the run avoids the high-rho regime (the library's default "
        "0.05 gives rho up to 40); issue 19 addresses that regime"
    ),
    "eta": (
        "0: GQ(lambda)'s secondary weights stay 0, so every demon is off-policy TD(lambda) "
        "with importance sampling; not tuned"
    ),
    "behaviour_step_size": "0.5, TaskQLearning's default step size in horde/robot/behaviours.py",
    "tiles": (
        "8 tilings x 10 bins of the reading over 0-1200 ticks per step (suspended reads about "
        "1070) and of each mode's clock: our choice, not tuned"
    ),
    "gammas, level_thresholds, settle_fraction": (
        "define the questions (what is asked), not how they are learned"
    ),
    "truth_every, truth_rollouts, truth_tail, window_steps": (
        "the measurement's budget: visits prime to the 100-step period, 16 stratified "
        "rollouts for pi = b, rollouts until gamma_max^K <= 1e-3"
    ),
    "tolerance, tight_tolerance": "the reporting thresholds of issue 20 (within 10% and 5%)",
    "wood_steps, suspended_steps": "the run's budget (20000 steps, 2000 s, per phase)",
}


def run(settings: ManyQuestionsSettings) -> dict[str, Any]:
    """Select α and λ on the selection seeds, run the reported horde with them on every reported
    seed's stream, measure each stream's truths from its own seed, score, and write the data:
    the first seed's in full (the figure's), every seed's headline figures with their mean and
    interval (``across_seeds``)."""
    started = time.perf_counter()
    chosen, selection_scores = select(settings)
    print(f"many_questions: selection {time.perf_counter() - started:.0f} s", flush=True)
    _, specs = build_questions(settings)
    phases = [Phase("wood", settings.wood_steps), Phase("suspended", settings.suspended_steps)]
    summaries, first = [], None
    for seed in settings.reported_seeds:
        started = time.perf_counter()
        learned = learn(settings, seed, phases, [chosen])
        scores = _scored(learned, 0, specs, ground_truths(learned.visits, specs, settings, seed),
                         phases, settings)  # fmt: skip
        summaries.append(summarise(scores, specs, phases, settings))
        if first is None:
            first = learned, scores
        # wall times are printed, not stored: a rebuild must reproduce results.json byte for byte
        print(
            f"many_questions: seed {seed}: stream and learning {learned.stream_seconds:.0f} s "
            f"(stepping the hordes {learned.learn_seconds / learned.stream_seconds:.0%} of it), "
            f"truths and scores {time.perf_counter() - started - learned.stream_seconds:.0f} s",
            flush=True,
        )
    assert first is not None
    learned, scores = first
    visits = learned.visits
    results = summaries[0]
    results["alpha_total"], results["lam"] = chosen.alpha_total, chosen.lam
    results["features"] = learned.n_features
    results["n_visits"] = int(visits.t.size)
    results["reported_seeds"] = settings.reported_seeds
    results["across_seeds"] = across_seeds(summaries, settings.reported_seeds)
    # a setting with one value on its grid is not tuned: it is recorded as fixed
    grids = {"alpha_total": settings.alpha_total_grid, "lam": settings.lam_grid}
    fixed = dict(FIXED)
    for name, values in grids.items():
        if len(values) == 1:
            fixed[name] = (
                f"{values[0]:g}, our choice, not tuned (one value, to keep the selection cheap)"
            )
    results["selection"] = selection_record(
        selection_scores["seeds"],
        {name: list(values) for name, values in grids.items() if len(values) > 1},
        SELECTION_CRITERION,
        {"alpha_total": chosen.alpha_total, "lam": chosen.lam},
        fixed,
        reported_seeds=settings.reported_seeds,
    )
    results["selection_scores"] = selection_scores
    out = settings.out_dir
    table = pd.DataFrame([{**asdict(s), "off_policy": s.off_policy} for s in specs])
    table.index.name = "question"
    atomic_write(out / "questions.csv", lambda tmp: table.to_csv(tmp))
    write_csv(out / "errors.csv", scores.frame())
    atomic_write_json(out / "metadata.json", run_metadata(settings, settings.reported_seeds))
    atomic_write_json(out / "results.json", {"many_questions": results})
    return {"many_questions": results}


def console(args: list[str] | None = None) -> None:
    """``python -m experiments.many_questions``: parse the command line and run."""
    settings = command_line(ManyQuestionsSettings, "python -m experiments.many_questions", args)
    summary = run(settings)["many_questions"]
    seeds = summary["across_seeds"]

    def phase(name: str, v: dict[str, Any]) -> str:
        ten = seeds["by_phase"][name]["fraction_within_10pct"]
        ci = ten["ci95"]
        interval = "" if ci is None else f" [{ci[0]:.1%}, {ci[1]:.1%}]"
        first = f"seed {summary['reported_seeds'][0]}: {v['fraction_within_10pct']:.1%}"
        return f"{name} {ten['mean']:.1%}{interval} ({first})"

    print(
        f"many_questions: {summary['n_questions']} questions ({summary['n_off_policy']} "
        f"off-policy), alpha_total {summary['alpha_total']}, lam {summary['lam']}; NRMSE "
        f"within 10% at the end of each phase, mean over seeds {seeds['seeds']} [95% t]: "
        + ", ".join(phase(p, v) for p, v in summary["by_phase"].items())
    )
