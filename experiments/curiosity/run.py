"""One run of the curiosity study (a behaviour's robots through wood then suspended, their
demons' errors against the physical truth, per-robot convergence; see the package doc), and the
sweep of every run that writes data/curiosity/: ``python -m experiments.curiosity --help``."""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from experiments.common.convergence import convergence_step, relative_error, stop_truths
from experiments.common.files import command_line, write_csv
from experiments.common.stats import median_ci
from experiments.common.stream import (
    DemonSettings,
    DivergenceGuard,
    StreamRecord,
    StreamStep,
    WheelSettings,
    record_stream,
)
from experiments.curiosity.analysis import finite_or_none, study, summarise
from experiments.curiosity.rewards import IntrospectiveCuriosity
from experiments.curiosity.settings import (
    PHASES,
    SELECTION_PREFIX,
    RunSettings,
    StudySettings,
    make_behaviour,
)
from horde._state import part_of, prefixed, rng_state, set_rng_state
from horde.learners.gq import GQLambda
from horde.provenance import atomic_write_json, run_metadata, to_jsonable
from horde.robot.behaviours import GradientBandit
from horde.robot.encoding import (
    FIG1_STATE,
    N_LEVELS,
    N_MODES,
    N_SEED_STATES,
    STOP,
    seed_state,
    state_action_index,
    stop_rho,
)
from horde.robot.truth import (
    empirical_stopping_steps,
    reachable_levels,
    stopping_steps,
    visit_means,
)
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S, ROTATE, WheelBatch, WheelState, rest_state
from horde.sparse import SparseFeatures
from horde.sweep import load_results, run_sweep

__all__ = ["Distractors", "console", "main", "reachable_states", "reference_truth", "run"]


class Distractors:
    """Distractor demons, a :class:`~experiments.common.stream.CuriositySource`.

    Distractor k of robot b predicts q = ⟨r ~ N(0, 1) i.i.d., z = 0, γ = 0, π = STOP⟩ over the
    demon's features: its answer is 0 everywhere, but with a constant step size its θ never
    stops moving, so its share of r_c never vanishes: learning progress that is not learning.
    """

    def __init__(self, per_robot: int, demon: DemonSettings) -> None:
        self.per_robot = per_robot
        self.demon = demon
        self.learner: GQLambda | None = None
        self.rng = np.random.default_rng(0)

    def start(self, batch_size: int, n_features: int, rng: np.random.Generator) -> None:
        d = self.demon
        self.learner = GQLambda(batch_size * self.per_robot, n_features, d.alpha, d.eta, 0.0)
        self.rng = rng
        self._zeros = np.zeros(batch_size * self.per_robot)

    def step(self, step: StreamStep) -> NDArray[np.float64]:
        """One update of every distractor; returns each robot's summed ‖Δθ‖, (B,)."""
        learner = self.learner
        assert learner is not None, "start was not called"
        n_states = step.demons.n_states
        phi = state_action_index(step.demon_state, step.action, n_states)
        phi_bar = state_action_index(step.next_demon_state, STOP, n_states)
        rho = stop_rho(step.action, step.behaviour_probability)
        noise = self.rng.standard_normal(learner.n_demons)
        learner.update(
            SparseFeatures(np.repeat(phi, self.per_robot)[:, None], None, learner.n_features),
            np.repeat(rho, self.per_robot),
            noise,
            self._zeros,
            self._zeros,
            SparseFeatures(np.repeat(phi_bar, self.per_robot)[:, None], None, learner.n_features),
        )
        return learner.last_theta_change_norm(2).reshape(-1, self.per_robot).sum(axis=1)

    def get_state(self) -> dict[str, Any]:
        """The distractors' learner and noise generator, for a stream checkpoint."""
        assert self.learner is not None, "start was not called"
        return {"rng": rng_state(self.rng), **prefixed("learner", self.learner.get_state())}

    def set_state(self, state: dict[str, Any]) -> None:
        assert self.learner is not None, "start was not called"
        set_rng_state(self.rng, state.get("rng"), "rng")
        self.learner.set_state(part_of("learner", state))


def reachable_states(surface: str, control_period_s: float = 0.1) -> list[int]:
    """The seed states the dynamics reach: levels seen spinning up and stopping, × both modes."""
    levels = reachable_levels(surface, control_period_s)
    return sorted(int(seed_state(lev, m)) for lev in levels for m in range(N_MODES))


#: wheels (encoder phases) over which the reference truth is averaged, and their fixed seed
REFERENCE_WHEELS = 32
REFERENCE_SEED = 0
#: ROTATE steps of the reference's spin-up from rest (the wheel is at full speed well before)
REFERENCE_SPIN_UP_STEPS = 200


@functools.lru_cache(maxsize=8)
def reference_truth(surface: str, wheel: WheelSettings) -> tuple[float, ...]:
    """The behaviour-independent truth of every seed state on ``surface``, (N_SEED_STATES,).

    One fixed set of start states per surface, the same for every behaviour and robot:
    ``REFERENCE_WHEELS`` wheels (encoder phases uniform, seed ``REFERENCE_SEED``) spin up from
    rest under ROTATE for ``REFERENCE_SPIN_UP_STEPS`` steps, then hold STOP until the reading is
    0. The start set of level l is every wheel state before an action whose preceding reading is
    in level l: on the way down from full speed for every level, and on the way up only below
    the top level (so that the top level is not dominated by steady full speed). Then

        truth(l, mode) = mean over the start states x of level l of K(x),

    K(x) the true steps to a zero reading with STOP held from x (the same for both desired
    modes: the physics does not see the mode); NaN for a level no start state is in.
    """
    rng = np.random.default_rng(REFERENCE_SEED)
    wheels = WheelBatch(surface, REFERENCE_WHEELS, rng=rng, **vars(wheel))
    start = rest_state(REFERENCE_WHEELS)
    wheels.reset(start._replace(encoder_residual=rng.uniform(0.0, 1.0, REFERENCE_WHEELS)))
    levels = np.zeros(REFERENCE_WHEELS, np.int64)
    states: list[WheelState] = []
    state_levels: list[np.ndarray] = []
    top = N_LEVELS - 1
    for _ in range(REFERENCE_SPIN_UP_STEPS):
        states.append(wheels.state)
        state_levels.append(np.where(levels < top, levels, -1))  # -1: not in the start set
        _, levels, _ = wheels.step(np.full(REFERENCE_WHEELS, ROTATE))
    moving = np.ones(REFERENCE_WHEELS, bool)
    while moving.any():
        states.append(wheels.state)
        state_levels.append(np.where(moving, levels, -1))
        ticks, levels, _ = wheels.step(np.full(REFERENCE_WHEELS, STOP))
        moving &= ticks != 0
    level = np.concatenate(state_levels)
    keep = level >= 0
    fields = [np.concatenate([getattr(x, f) for x in states])[keep] for f in WheelState._fields]
    batch = WheelBatch(surface, int(keep.sum()), rng=rng, **vars(wheel))
    k = stopping_steps(batch, WheelState(*fields), max_steps=2000)
    sums = np.bincount(level[keep], weights=k, minlength=N_LEVELS)
    counts = np.bincount(level[keep], minlength=N_LEVELS)
    with np.errstate(invalid="ignore", divide="ignore"):
        by_level = sums / counts
    return tuple(float(by_level[s // N_MODES]) for s in range(N_SEED_STATES))


def run(settings: RunSettings, seed: int) -> dict[str, Any]:
    """One run: the behaviour's batch of robots, their convergence and error curves."""
    behaviour = make_behaviour(settings.behaviour, settings.epsilon, settings.r_c_scale)
    noise = settings.encoder_noise if settings.condition == "encoder_noise" else 0.0
    wheel = dataclasses.replace(settings.wheel, encoder_noise=noise)
    guard = DivergenceGuard(settings.divergence_bound)
    per_robot = settings.n_distractors if settings.condition == "distractors" else 0
    reward: IntrospectiveCuriosity | None = None
    if settings.reward == "eq1_fixed":  # the seed's Eq. 1 from the fixed-α demon, as ever
        sources = [Distractors(per_robot, settings.demon)] if per_robot else []
    else:  # an Autostep twin of the demon, Autostep distractors, the reward over them all
        sources = []
        d = settings.demon
        reward = IntrospectiveCuriosity(settings.reward, per_robot, settings.introspective,
                                        d.eta, d.lam)  # fmt: skip
    rec = record_stream(
        behaviour,
        settings.phases,
        settings.batch_size,
        seed,
        settings.demon,
        wheel,
        settings.task,
        curiosity_sources=sources,
        divergence=guard,
        curiosity_reward=reward,
    )
    truth_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(5)[4])
    out: dict[str, Any] = {"behaviour": settings.behaviour, "condition": settings.condition}
    out["diverged_at"] = guard.diverged_at.tolist()
    start = 0
    for i, (label, phase) in enumerate(zip(PHASES, settings.phases, strict=True)):
        sl = slice(start, start + phase.steps)
        start += phase.steps
        out[label] = _phase_result(
            settings, rec, guard.diverged_at, sl, phase.surface, wheel, truth_rng
        )
        if rec.arm_probabilities and isinstance(behaviour, GradientBandit):
            arms = [arm.name for arm in behaviour.arms]
            mean = rec.arm_probabilities[i].mean(axis=0)
            out[label]["bandit_arm_probabilities"] = dict(zip(arms, mean.tolist(), strict=True))
    out["task_reward"] = rec.task_reward.mean(axis=0).tolist()
    return out


def _phase_result(
    settings: RunSettings,
    rec: StreamRecord,
    diverged_at: NDArray[np.int64],
    sl: slice,
    surface: str,
    wheel: WheelSettings,
    rng: np.random.Generator,
) -> dict[str, Any]:
    state, action, q = rec.state[sl], rec.action[sl], rec.stop_values[sl]
    n_t, n_b = state.shape
    stop_visit = action == STOP
    where = np.nonzero(stop_visit)
    start = WheelState(*(np.ascontiguousarray(f[where]) for f in rec.before(sl)))
    k = stop_truths(surface, start, wheel, rng)
    # truth[b, s]: mean true stopping steps over robot b's STOP-visits to s (NaN if none)
    truth, visits = visit_means(k, where[1], n_b, state[where], N_SEED_STATES)
    reference = np.array(reference_truth(surface, wheel))
    rel = relative_error(q, reference[None, None])  # (T, B, 16), one truth for every behaviour
    own = relative_error(q[:, :, FIG1_STATE], truth[None, :, FIG1_STATE])  # (T, B)
    diverged = (diverged_at >= 0) & (diverged_at < sl.stop)
    t_abs = np.arange(sl.start, sl.stop)[:, None]
    after_divergence = diverged[None, :] & (t_abs >= diverged_at[None, :])
    rel[after_divergence] = np.inf
    own[after_divergence] = np.inf
    reach = reachable_states(surface, wheel.control_period_s)
    errors = {"fig1_state": rel[:, :, FIG1_STATE], "all_states": rel[:, :, reach].max(axis=2)}
    own_conv = convergence_step(own, settings.band, settings.min_hold_steps)
    full_speed = empirical_stopping_steps(
        surface, n_seeds=32, noise=wheel.encoder_noise, control_period=wheel.control_period_s
    ).mean
    vs_full_speed = np.abs(q[-1, :, FIG1_STATE] - full_speed) / full_speed
    result: dict[str, Any] = {
        "surface": surface,
        "steps": n_t,
        "reachable_states": reach,
        "reference_truth": [finite_or_none(x) for x in reference],
        "fig1_truth": [finite_or_none(x) for x in truth[:, FIG1_STATE]],
        # convergence against the robot's own visit-weighted truth (the old criterion, kept
        # as a diagnostic: it depends on the behaviour)
        "fig1_own_truth_convergence_step": [int(c) if c >= 0 else None for c in own_conv],
        "fig1_stop_visits": visits[:, FIG1_STATE].tolist(),
        "full_speed_truth": full_speed,
        "error_vs_full_speed": [finite_or_none(x) for x in vs_full_speed],
        "unvisited_reachable": (visits[:, reach] == 0).sum(axis=1).tolist(),
        "task_reward": rec.task_reward[sl].mean(axis=0).tolist(),
        "curiosity_reward": rec.curiosity[sl].mean(axis=0).tolist(),
        # does r_c vanish once the demon has learnt? the last fifth of the phase
        "late_curiosity_reward": rec.curiosity[sl][-max(n_t // 5, 1) :].mean(axis=0).tolist(),
        "stop_fraction": stop_visit.mean(axis=0).tolist(),
    }
    every = settings.curve_every
    for measure, err in errors.items():
        conv = convergence_step(err, settings.band, settings.min_hold_steps)
        med, lo, hi = median_ci(err[::every])
        result[measure] = {
            "convergence_step": [int(c) if c >= 0 else None for c in conv],
            # never censored: the phase's mean error, each step's error clipped at 1 (100 %)
            "mean_error": np.minimum(err, 1.0).mean(axis=0).tolist(),
            "final_error": [finite_or_none(e) for e in err[-1]],
            "curve_t": list(range(0, n_t, every)),
            "curve_median": [_rounded(v) for v in med],
            "curve_lo": [_rounded(v) for v in lo],
            "curve_hi": [_rounded(v) for v in hi],
        }
    return result


def _rounded(x: float) -> float | None:
    """Curve values to 4 significant digits (the figure needs no more; keeps files small)."""
    return float(f"{x:.4g}") if math.isfinite(x) else None


def main(settings: StudySettings) -> Path:
    """Run (or resume) every run, then write the tidy tables, metadata.json and results.json."""
    specs = settings.specs()
    out = settings.out_dir
    paths = run_sweep(
        run,
        specs,
        out / "runs",
        executor=settings.executor,
        max_workers=settings.max_workers,
        slurm_parameters=settings.slurm_parameters,
        description="curiosity",
    )
    named = dict(zip((s.name for s in specs), load_results(paths), strict=True))
    selection = [r for name, r in named.items() if name.startswith(SELECTION_PREFIX)]
    results = [r for name, r in named.items() if not name.startswith(SELECTION_PREFIX)]
    summary, per_seed, curves = summarise(results)
    content: dict[str, Any] = {
        "curiosity": summary,
        "curiosity_study": study(
            results, summary, selection, settings.selection_seed, settings.seed
        ),
    }
    written = [
        write_csv(out / "per_seed.csv", per_seed, None),
        write_csv(out / "error_curves.csv", curves, None),
    ]
    # The results hold only what the runs determine; where and when they ran is metadata.
    content["curiosity_study"]["settings"] = to_jsonable(settings.run)
    # the narrowest velocity level in encoder ticks per control step (the report compares the
    # encoder noise with it)
    widths = np.diff(LEVEL_EDGES_COUNTS_PER_S) * settings.run.wheel.control_period_s
    content["curiosity_study"]["level_width_ticks_per_step"] = float(widths.min())
    content["curiosity_study"]["reference_wheels"] = REFERENCE_WHEELS
    metadata = run_metadata(settings, settings.seed, runs=[s.name for s in specs])
    written.append(atomic_write_json(out / "metadata.json", metadata))
    written.append(atomic_write_json(out / "results.json", content))
    overall = content["curiosity_study"]["overall"]
    answer = next(k for k in ("yes", "no", "undecided", "mixed") if overall[k])
    print(f"curiosity at least as efficient as the selected alternation (paired, Holm): {answer}")
    print(f"wrote {len(paths)} run files in {out / 'runs'} and " + ", ".join(map(str, written)))
    return written[-1]


def console(args: list[str] | None = None) -> Path:
    """``python -m experiments.curiosity``: the study's settings from ``args`` (default: the
    command line), then :func:`main`."""
    return main(command_line(StudySettings, "python -m experiments.curiosity", args))
