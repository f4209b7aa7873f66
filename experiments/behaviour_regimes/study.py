r"""Knowledge maintained under the robot's real behaviour (issue 19): the many-questions horde
(``python -m experiments.behaviour_regimes [--help]``) at behaviour ε from 0.2 down to 0.002.

A target policy that is deterministic and a behaviour that explores with ε give the ratio
ρ_t = π(a_t|s_t) / b(a_t|s_t) up to 2/ε: 10 at ε = 0.2, 1000 at ε = 0.002 (the real Critterbot
log repeats its last action 99.8% of the time). For every ε and every learner of
:data:`LEARNERS` (GQ(λ) without and with its gradient correction η, true online GQ(λ), and the
bounded-trace GTB(λ) and gradient Retrace of :mod:`horde.learners.bounded`, whose trace
e_t = φ_t + γ_t κ_t e_{t−1} is cut by κ_t = λπ(a_t|s_t) or λ min(1, ρ_t) ≤ λ), one stream per
seed feeds a horde of every question of :mod:`experiments.many_questions` (wood, then
suspended), and each answer V^π(s) = Σ_a π(a|s) Q(s, a) is scored against that stream's own
truth rollouts exactly as many questions scores it (its
:func:`~experiments.many_questions.analysis.summarise`).

Each (learner, ε)'s α is chosen on a selection seed that is never reported (:func:`choose`).
Beside the learners, each reported stream gets the features' ceiling (:mod:`.ceiling`): one
least-squares answer per question in the same features, fit to the truths, which tells a
shortfall of the features from one of the learners. The longer arm runs the same seeds at one
ε (``longer_epsilon``) with ``longer_steps`` per phase, for a few learners at their chosen α,
and its ceiling: does more time to learn close the gap? Every run is one file of ``runs/``
(:mod:`horde.sweep`): a stopped study resumes.

``max_abs_theta_over_bound`` is max over the visited states, questions, phases and seeds of
|V^π(s)| / bound_q, with bound_q = max|cumulant| / (1 − γ) (the cumulant's largest value over
the stream's visits; 1 for a level indicator) and, for a time question, the longest time the
stream's truths measured.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from experiments.behaviour_regimes.analysis import BARS, aggregate, aggregate_ceiling, verdicts
from experiments.behaviour_regimes.ceiling import DECIMALS, CeilingRunSettings, ceiling_one
from experiments.common.files import command_line
from experiments.common.selection import selection_record, selection_seeds
from experiments.common.stream import Phase, StreamStep
from experiments.many_questions.analysis import finite_or_none, score, summarise
from experiments.many_questions.questions import (
    SPEED_SCALE,
    QuestionSpec,
    WheelObservation,
    build_questions,
)
from experiments.many_questions.run import HordeObserver, Learner, learn
from experiments.many_questions.settings import ManyQuestionsSettings
from experiments.many_questions.truths import Visits, ground_truths
from experiments.paths import RUNS_DIR
from horde.learners.autostep import AutostepGQLambda
from horde.learners.bounded import RetraceGQ, TreeBackupGQ
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from horde.provenance import atomic_write_json, run_metadata
from horde.sweep import EXECUTORS, RunSpec, load_results, run_sweep

FloatArray = NDArray[np.float64]
#: a run's kind: a selection run, a reported one, or one of the longer arm
RunKind = Literal["selection", "reported", "longer"]


def capped_autostep(
    n_demons: int, n_features: int, alpha: Any, eta: Any, lam: Any, backend: str = "numba"
) -> AutostepGQLambda:
    """Autostep GQ(λ) (Mahmood et al. 2012's adaptive step sizes; μ = 0.01, τ = 10⁴) whose
    step sizes never exceed their initial α (``alpha_max``) and whose trace truncates the ratio
    at 1 (``rho_max``, Retrace's c = λ min(1, ρ)): adaptive step sizes that cannot grow past
    the fixed-α learner's, on a trace that cannot grow with ρ."""
    return AutostepGQLambda(n_demons, n_features, alpha, eta, lam, alpha_max=alpha,
                            rho_max=1.0, backend=backend)  # fmt: skip


#: name → (learner class or factory, whether it takes the settings' η; else η = 0)
LEARNERS: dict[str, tuple[Callable[..., Any], bool]] = {
    "gq": (GQLambda, False),
    "gq_eta": (GQLambda, True),
    "true_online": (TrueOnlineGQLambda, True),
    "tree_backup": (TreeBackupGQ, True),
    "retrace": (RetraceGQ, True),
    "autostep_capped": (capped_autostep, True),
}


def epsilon_key(epsilon: float) -> str:
    """ε as results.json's key: ``"0.01"``."""
    return f"{epsilon:g}"


@dataclass(frozen=True)
class RunSettings:
    """One run: a stream at ``questions.epsilon`` feeding a horde per (learner, α_total)."""

    questions: ManyQuestionsSettings
    candidates: tuple[tuple[str, float], ...]
    lam: float
    eta: float


@dataclass(frozen=True)
class BehaviourRegimesSettings:
    """The study's settings (flat; the questions, their features and the wheel are many
    questions' defaults)."""

    seed: int = 0
    """the first reported seed; seeds ``seed`` … ``seed + n_seeds − 1`` are reported"""
    n_seeds: int = 10
    """reported streams per ε"""
    epsilons: tuple[float, ...] = (0.2, 0.05, 0.01, 0.002)
    """the task behaviour's exploration ε (ρ ≤ 2/ε for a deterministic target)"""
    learners: tuple[str, ...] = tuple(LEARNERS)
    """the learners compared (names of LEARNERS)"""
    alpha_total_grid: tuple[float, ...] = (0.03, 0.1, 0.3, 0.9)
    """α times the active features: the values the selection tries per (learner, ε)"""
    lam: float = 0.9
    """every demon's λ (many questions' value, not tuned)"""
    eta: float = 0.1
    """η of the learners that take one (the soak horde's value, not tuned)"""
    wood_steps: int = 5_000
    """reported steps on wood (as the selection's)"""
    suspended_steps: int = 5_000
    """reported steps suspended, after wood"""
    selection_wood_steps: int = 5_000
    """the selection run's steps on wood"""
    selection_suspended_steps: int = 5_000
    """the selection run's steps suspended"""
    longer_epsilon: float = 0.002
    """the longer arm's ε: the reported seeds again, with ``longer_steps`` per phase, to tell a
    shortfall of learning time from one of the learners"""
    longer_steps: int = 20_000
    """the longer arm's steps per phase (many questions' length)"""
    longer_learners: tuple[str, ...] = ("gq", "tree_backup")
    """the longer arm's learners, each at the α the selection chose for its ε"""
    ceiling_fit_every: int = 1
    """the features' ceiling (:mod:`.ceiling`) fits on every this-th step of each phase's last
    window (1: every step that is not scored, the most the window offers)"""
    executor: str = "local"
    """local (parallel processes), serial, submitit-local or slurm (:mod:`horde.sweep`)"""
    max_workers: int | None = None
    """processes for the local executor (default: the cores)"""
    out_dir: Path = RUNS_DIR / "behaviour_regimes"
    """where runs/, results.json and metadata.json are written"""

    def __post_init__(self) -> None:
        if not self.epsilons or any(not 0.0 < e < 1.0 for e in self.epsilons):
            raise ValueError(f"epsilons must be values in (0, 1); got {self.epsilons!r}")
        unknown = [n for n in self.learners if n not in LEARNERS]
        if not self.learners or unknown:
            raise ValueError(f"learners must be names of {sorted(LEARNERS)}; got {self.learners!r}")
        if not isinstance(self.n_seeds, int) or self.n_seeds < 2:
            raise ValueError(f"n_seeds must be an int >= 2 (an interval); got {self.n_seeds!r}")
        if not self.alpha_total_grid or any(not 0 < a < 1 for a in self.alpha_total_grid):
            raise ValueError(f"alpha_total_grid must be in (0, 1); got {self.alpha_total_grid!r}")
        if not 0.0 <= self.lam <= 1.0:
            raise ValueError(f"lam must be in [0, 1]; got {self.lam!r}")
        if not self.eta >= 0.0:
            raise ValueError(f"eta must be >= 0; got {self.eta!r}")
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}; got {self.executor!r}")
        if self.longer_epsilon not in self.epsilons:
            raise ValueError(
                f"longer_epsilon must be one of epsilons {self.epsilons}; got "
                f"{self.longer_epsilon!r}"
            )
        if not self.longer_learners or not set(self.longer_learners) <= set(self.learners):
            raise ValueError(
                f"longer_learners must be some of learners {self.learners}; got "
                f"{self.longer_learners!r}"
            )
        for run in ("selection", "reported", "longer"):  # many questions checks the rest
            self.questions(self.longer_epsilon, run)
        self.ceiling_settings(self.epsilons[0], "reported")

    @property
    def reported_seeds(self) -> list[int]:
        return list(range(self.seed, self.seed + self.n_seeds))

    def questions(self, epsilon: float, run: RunKind) -> ManyQuestionsSettings:
        """Many questions' settings of one run of this kind (its phases in ``wood_steps``)."""
        wood, suspended = {
            "selection": (self.selection_wood_steps, self.selection_suspended_steps),
            "reported": (self.wood_steps, self.suspended_steps),
            "longer": (self.longer_steps, self.longer_steps),
        }[run]
        return ManyQuestionsSettings(
            seed=0, n_reported_seeds=1, wood_steps=wood, suspended_steps=suspended,
            epsilon=epsilon, out_dir=self.out_dir,
        )  # fmt: skip

    def ceiling_settings(self, epsilon: float, run: RunKind) -> CeilingRunSettings:
        """The features' ceiling of one run of this kind: the state counts as off the task's
        path for one mode's length after an off-task action."""
        questions = self.questions(epsilon, run)
        mode_steps = max(questions.task.rotate_steps, questions.task.stop_steps)
        return CeilingRunSettings(questions, self.ceiling_fit_every, mode_steps)

    def run_settings(self, epsilon: float, candidates: Sequence[tuple[str, float]],
                     run: RunKind) -> RunSettings:  # fmt: skip
        return RunSettings(self.questions(epsilon, run), tuple(candidates), self.lam,
                           self.eta)  # fmt: skip


class GuardedObserver(HordeObserver):
    """Many questions' observer, but a candidate whose horde diverges (FloatingPointError)
    stops learning and answers NaN from then on, while the others go on."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.diverged_at: dict[int, int] = {}  # candidate → the step it diverged at
        self._t = 0

    def answering(self, h: int) -> bool:
        return h // 2 not in self.diverged_at  # hordes 2k and 2k + 1 are candidate k's

    def step_hordes(
        self,
        observation: WheelObservation,
        action: int,
        b: float,
        next_observation: WheelObservation,
    ) -> None:
        for h, horde in enumerate(self.hordes):
            if h // 2 in self.diverged_at:
                continue
            try:
                horde.step(observation, action, b, next_observation)
            except FloatingPointError:  # the learner left every weight as it was
                self.diverged_at[h // 2] = self._t

    def on_step(self, step: StreamStep) -> None:
        self._t = int(step.t)
        super().on_step(step)


def bounds(specs: Sequence[QuestionSpec], visits: Visits, truth: FloatArray) -> FloatArray:
    """Each question's bound (module docstring), (D,)."""
    largest = {
        "speed": float(np.max(np.abs(visits.reading))) / SPEED_SCALE,
        "current": float(np.max(np.abs(visits.current))),
        "level": 1.0,
    }
    out = np.empty(len(specs))
    for d, s in enumerate(specs):
        if s.kind == "discounted":
            out[d] = largest[s.signal] / (1.0 - s.gamma)
        else:
            out[d] = float(np.max(truth[:, d]))
    if not np.all(out > 0):
        raise ValueError(f"a question's bound is not positive: {out[out <= 0]}")
    return out


def run_one(settings: RunSettings, seed: int) -> dict[str, Any]:
    """One stream and every candidate's scores (a sweep's run)."""
    mq = settings.questions
    _, specs = build_questions(mq)
    phases = [Phase("wood", mq.wood_steps), Phase("suspended", mq.suspended_steps)]
    learners = []
    for name, alpha_total in settings.candidates:
        kind, takes_eta = LEARNERS[name]
        learners.append(Learner(alpha_total, settings.lam, kind,
                                settings.eta if takes_eta else 0.0))  # fmt: skip
    observers: list[GuardedObserver] = []

    def observer(*args: Any) -> GuardedObserver:
        observers.append(GuardedObserver(*args))
        return observers[-1]

    learned = learn(mq, seed, phases, learners, observer_class=observer)
    truth, standard_error = ground_truths(learned.visits, specs, mq, seed)
    bound = bounds(specs, learned.visits, truth)
    n = len(specs)
    out = []
    for k, (name, alpha_total) in enumerate(settings.candidates):
        prediction = learned.visits.prediction[:, k * n : (k + 1) * n]
        scores = score(learned.visits.t, prediction, truth, standard_error, phases, mq)
        summary = summarise(scores, specs, phases, mq)
        with np.errstate(invalid="ignore"):
            over = np.abs(prediction) / bound
        largest = float(np.nanmax(over)) if np.isfinite(over).any() else None
        last = {p.surface: int(np.flatnonzero(scores.phase == i)[-1]) for i, p in enumerate(phases)}
        out.append({
            "learner": name, "alpha_total": alpha_total,
            "diverged_at": observers[0].diverged_at.get(k),
            "fraction_within_10pct": summary["fraction_within_10pct"],
            "median_nrmse": summary["median_nrmse"],
            "by_phase": {p: v["fraction_within_10pct"] for p, v in summary["by_phase"].items()},
            "max_abs_prediction_over_bound": largest,
            # per question, for analyses beyond the headline: its NRMSE at each phase's end
            # (None where not finite) and its largest |answer| / bound
            "end_nrmse": {p: [finite_or_none(x) for x in scores.nrmse[j]] for p, j in last.items()},
            "max_over_bound_by_question": [finite_or_none(x) for x in np.nanmax(
                np.where(np.isfinite(over), over, np.nan), axis=0, initial=-np.inf)],
        })  # fmt: skip
    return {"epsilon": mq.epsilon, "candidates": out, "n_questions": n}


#: the largest |answer| over its bound a selected α may reach on the selection stream (the bar's)
STABLE_OVER_BOUND = BARS["0.01"]["max_over_bound"]

SELECTION_CRITERION = (
    "per (learner, epsilon), on the selection seed's stream (selection_wood_steps on wood, then "
    "selection_suspended_steps suspended) a horde per alpha_total of the grid; a value is "
    "stable when its horde did not diverge and its largest |answer| over its question's bound "
    "is at most 2 (issue 19's bar); among the stable values the least score wins, the score "
    "being the larger of the two phases' median NRMSE over all questions in the phase's last "
    "window (infinite when more than half the questions have no finite error); with no stable "
    "value, the least largest |answer| over its bound; exact ties broken by the grid's order "
    "(alpha_total ascending)"
)

FIXED = {
    "lam": "0.9, many questions' value, not tuned",
    "eta": "0.1 for gq_eta, true_online, tree_backup and retrace (the soak horde's value), 0 for "
    "gq; not tuned",
    "wood_steps, suspended_steps": (
        "the run's budget: 5000 steps per phase, as the selection's (many questions runs "
        "20000), so that 6 learners x 4 epsilons x 10 seeds, and 4 values of alpha_total on a "
        "selection seed, fit in about an hour on 2 cores"
    ),
    "autostep_capped": (
        "Autostep GQ(lambda) at the published mu = 0.01, tau = 10^4, alpha_total its initial "
        "step size and its ceiling, the ratio in its trace truncated at 1 (the adaptation "
        "study found that the published Autostep needs a ceiling; issue 19 asks for adaptive "
        "step sizes that cannot blow up); the only learner with adaptive step sizes here"
    ),
    "questions, features, truths": "many questions' defaults (what is asked and how it is scored)",
    "longer_epsilon, longer_steps, longer_learners": (
        "0.002, the smallest epsilon (the real robot's regime); 20000 steps per phase, many "
        "questions' length; gq and tree_backup, GQ(lambda) and a bounded-trace learner; each "
        "at the alpha_total chosen for its epsilon on 5000-step phases, not chosen again"
    ),
    "ceiling_fit_every": (
        "1, every step of the window that is not scored: the most the window offers the fit "
        "(every third step, the first choice, left the states an exploratory action makes "
        "short of rows and so understated the features); the ceiling is a yardstick read on "
        "the reported streams, and nothing is chosen from it"
    ),
}


def choose(selected: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Per learner, the α_total of ``SELECTION_CRITERION`` from one selection run."""
    best: dict[str, tuple[Any, float]] = {}
    for c in selected:
        over = c["max_abs_prediction_over_bound"]
        over = math.inf if over is None else float(over)
        stable = c["diverged_at"] is None and over <= STABLE_OVER_BOUND
        median = math.inf if c["median_nrmse"] is None else float(c["median_nrmse"])
        key = (0, median) if stable else (1, over)  # any stable value before any other
        if c["learner"] not in best or key < best[c["learner"]][0]:
            best[c["learner"]] = (key, c["alpha_total"])
    return {name: alpha for name, (_, alpha) in best.items()}


def run_any(settings: RunSettings | CeilingRunSettings, seed: int) -> dict[str, Any]:
    """A sweep's run of either kind: a stream's learners (:func:`run_one`) or its features'
    ceiling (:func:`~.ceiling.ceiling_one`), so that one sweep keeps every core busy."""
    if isinstance(settings, CeilingRunSettings):
        return ceiling_one(settings, seed)
    return run_one(settings, seed)


def main(settings: BehaviourRegimesSettings) -> dict[str, Any]:
    """Select, run every reported stream, aggregate and write results.json and metadata.json.

    Two sweeps: the selection with every ceiling (which needs no α), then the longer arm with
    the reported runs (which need the chosen α), the longest runs first in each."""
    out = settings.out_dir
    [selection_seed] = selection_seeds(1)

    def sweep(specs: list[RunSpec], description: str) -> list[dict[str, Any]]:
        paths = run_sweep(run_any, specs, out / "runs", executor=settings.executor,
                          max_workers=settings.max_workers, description=description)  # fmt: skip
        return load_results(paths)

    grid = [(n, a) for n in settings.learners for a in settings.alpha_total_grid]
    selection = [
        RunSpec(
            f"select.eps{epsilon_key(e)}",
            settings.run_settings(e, grid, "selection"),
            selection_seed,
        )
        for e in settings.epsilons
    ]
    key = epsilon_key(settings.longer_epsilon)
    ceiling_specs = [
        RunSpec(f"ceiling.eps{epsilon_key(e)}.seed{s}",
                settings.ceiling_settings(e, "reported"), s)
        for e in settings.epsilons
        for s in settings.reported_seeds
    ] + [
        RunSpec(f"ceiling.longer.eps{key}.seed{s}",
                settings.ceiling_settings(settings.longer_epsilon, "longer"), s)
        for s in settings.reported_seeds
    ]  # fmt: skip
    first = sweep(selection + ceiling_specs, "selection and features' ceilings")
    chosen = {epsilon_key(r["epsilon"]): choose(r["candidates"])
              for r in first[: len(selection)]}  # fmt: skip
    ceiling_runs = first[len(selection) :]
    n_ceilings = len(settings.epsilons) * len(settings.reported_seeds)
    ceilings: dict[str, list[dict[str, Any]]] = {}
    for r in ceiling_runs[:n_ceilings]:
        ceilings.setdefault(epsilon_key(r["epsilon"]), []).append(r)
    longer_ceilings = ceiling_runs[n_ceilings:]
    # the longer arm: the same seeds at one ε, with longer phases and the α chosen for that ε
    longer = settings.questions(settings.longer_epsilon, "longer")
    longer_candidates = tuple((n, chosen[key][n]) for n in settings.longer_learners)
    longer_specs = [
        RunSpec(f"longer.eps{key}.seed{s}",
                RunSettings(longer, longer_candidates, settings.lam, settings.eta), s)
        for s in settings.reported_seeds
    ]  # fmt: skip
    reported = []
    for e in settings.epsilons:
        mine = chosen[epsilon_key(e)]
        candidates = [(n, mine[n]) for n in settings.learners]
        reported += [
            RunSpec(
                f"eps{epsilon_key(e)}.seed{s}", settings.run_settings(e, candidates, "reported"), s
            )
            for s in settings.reported_seeds
        ]
    second = sweep(longer_specs + reported, "longer phases and reported runs")
    longer_runs, results = second[: len(longer_specs)], second[len(longer_specs) :]
    by_epsilon: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        by_epsilon.setdefault(epsilon_key(r["epsilon"]), []).append(r)
    # each question's target policy (the questions do not depend on ε)
    _, questions = build_questions(settings.questions(settings.epsilons[0], "reported"))
    policies = [q.policy for q in questions]
    tolerance = settings.questions(settings.epsilons[0], "reported").tolerance
    learners = {
        n: {key: aggregate(runs, n, policies, tolerance) for key, runs in by_epsilon.items()}
        for n in settings.learners
    }
    content = {
        "behaviour_regimes": {
            "learners": learners,
            "epsilons": [epsilon_key(e) for e in settings.epsilons],
            "selection_seed": selection_seed,
            "reported_seeds": settings.reported_seeds,
            "n_questions": results[0]["n_questions"],
            "questions_by_policy": {p: policies.count(p) for p in dict.fromkeys(policies)},
            "verdicts": verdicts(learners),
            "feature_ceiling": {
                "epsilons": {
                    key: aggregate_ceiling(runs, policies, tolerance)
                    for key, runs in ceilings.items()
                },
                "fit_every": settings.ceiling_fit_every,
                "off_task_steps": settings.ceiling_settings(
                    settings.epsilons[0], "reported"
                ).off_task_steps,
                "decimals": DECIMALS,
            },
            "selection": selection_record(
                [selection_seed],
                {
                    f"alpha_total.{n}.{k}": list(settings.alpha_total_grid)
                    for k in chosen
                    for n in settings.learners
                },
                SELECTION_CRITERION,
                {f"alpha_total.{n}.{k}": a for k, c in chosen.items() for n, a in c.items()},
                FIXED,
                reported_seeds=settings.reported_seeds,
            ),
            "phases": {"wood": settings.wood_steps, "suspended": settings.suspended_steps},
            "longer_phases": {
                "epsilon": key,
                "steps": settings.longer_steps,
                "learners": {
                    n: aggregate(longer_runs, n, policies, tolerance)
                    for n in settings.longer_learners
                },
                "feature_ceiling": aggregate_ceiling(longer_ceilings, policies, tolerance),
            },
            "lam": settings.lam,
            "eta": settings.eta,
        }
    }
    atomic_write_json(out / "metadata.json", run_metadata(settings, settings.reported_seeds))
    atomic_write_json(out / "results.json", content)
    return content


def console(args: list[str] | None = None) -> None:
    """``python -m experiments.behaviour_regimes``: parse the command line and run."""
    settings = command_line(BehaviourRegimesSettings, "python -m experiments.behaviour_regimes",
                            args)  # fmt: skip
    r = main(settings)["behaviour_regimes"]
    for key, v in r["verdicts"].items():
        cell = r["learners"][v["best"]][key]
        gq = r["learners"]["gq"][key] if "gq" in r["learners"] else None
        beside = "" if gq is None else f"; gq {gq['fraction_within_10pct_mean']:.1%}"
        share = cell["fraction_within_10pct_mean"]
        print(f"behaviour_regimes: epsilon {key}: best {v['best']} {share:.1%} within 10%{beside}")
