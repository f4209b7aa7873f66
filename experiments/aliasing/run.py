r"""The fixed point a bounded-trace demon converges to on the seed's 16 states, exactly.

The time-to-stop demon, q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0}, π = STOP⟩, learns with gradient
Retrace (κ_t = λ min(1, ρ_t)) or GTB(λ) (κ_t = λ π(a_t|s_t)); with π = STOP deterministic and
b ≤ 1 both give κ_t = λ 1{a_t = STOP}, so they share one fixed point. Where the learner
converges, E[δ_t e_t] = 0 (its gradient correction vanishes there), with
e_t = φ_t + γ_t κ_t e_{t−1} and δ_t = r_{t+1} + γ_{t+1} θᵀφ̄_{t+1} − θᵀφ_t:

.. code-block:: text

    A θ* = b,   A = Σ_t e_t (φ_t − γ_{t+1} φ̄_{t+1})ᵀ,   b = Σ_t e_t r_{t+1}

summed over the stream's own transitions (LSTD with the learner's trace).
:func:`cut_trace_fixed_point` solves it in exact rational arithmetic over the features the
stream visits (θ stays 0 elsewhere), so the answer is the same bits on every CPU.

The stream is the soak's Fig. 1 stream (:mod:`experiments.soak`): one robot, the learned task
behaviour at ε = 0.01, ``steps_per_surface`` steps on wood, then as many suspended. The
question the soak's drift comes from is Q((level 7, ROTATE mode), STOP): the answer for a
STOP the behaviour takes only when it explores. Its truth (``true_steps``) restores the wheel
at every such STOP and holds STOP until the reading is 0. After that STOP the behaviour
ROTATEs again, κ = 0 cuts the trace, and the demon bootstraps from Q(s_{t+1}, STOP), where
s_{t+1} is nearly always (level 7, ROTATE mode) again: the state cannot tell one STOP from
a run of them, so the fixed point counts ≈ 1 / (1 − P(stay)) steps.

A second demon learns beside the seed's from the same stream, over the velocity level alone
(8 states; the wheel's physics does not depend on the desired mode). Its level 7 is also
visited by the STOP mode's runs of STOPs, which the behaviour follows to the end, so its
fixed point there is close to a Monte-Carlo mean.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from experiments.common.files import command_line, write_run_outputs
from experiments.common.selection import selection_record
from experiments.common.stream import (
    BEHAVIOUR_EPSILON,
    DemonSettings,
    check_positive_int,
    settings_record,
)
from experiments.paths import RUNS_DIR
from experiments.soak.run import MODES, Fig1Stream, largest_stream_answer, learner_class
from experiments.soak.settings import MemoryCheckSettings, SoakSettings
from horde.progress import progress
from horde.robot.encoding import N_SEED_STATES, ROTATE, STOP, state_level
from horde.robot.stopping import StoppingDemons
from horde.robot.truth import stopping_steps
from horde.robot.wheel import N_LEVELS, WheelBatch, WheelState

SURFACES = ("wood", "suspended")
#: every setting, and why it is not tuned (the results' selection record)
FIXED = {
    "demon": "Fig. 1's alpha, eta and lambda (experiments.common.stream.DemonSettings)",
    "epsilon": "Fig. 1's behaviour epsilon, as in the soak",
    "learner": "the soak's default, gradient Retrace (tree backup has the same fixed point)",
    "steps_per_surface": "thousands of exploratory STOPs at full speed on each surface",
    "min_stop_visits": "20, fixed before the run: rarer states have no stable equation",
}
#: the state whose STOP the soak's drift comes from: full speed, desired mode ROTATE
FOCUS_LEVEL, FOCUS_MODE = N_LEVELS - 1, ROTATE
FOCUS_STATE = 2 * FOCUS_LEVEL + FOCUS_MODE
#: the state Fig. 1 plots (full speed, desired mode STOP), for comparison
FIG1_STATE = 2 * FOCUS_LEVEL + STOP
#: the two demons' states: the seed's 16 (level, desired mode), and the velocity level alone
#: (the wheel's physics does not depend on the desired mode)
DEMON_STATES = ("seed_states", "level_states")


@dataclass(frozen=True)
class AliasingSettings:
    """The soak's Fig. 1 stream, shortened, and the fixed point of its bounded-trace demon."""

    seed: int = 0
    """seed of the wheel noise, behaviour and action draws (the soak's stream's)"""
    steps_per_surface: int = 1_000_000
    """control steps on wood, then as many suspended"""
    record_every: int = 10_000
    """steps between the learned Q(s, STOP) kept for the figure (trajectory.csv)"""
    learner: Literal["retrace", "tree_backup"] = "retrace"
    """the demon's bounded-trace learner (both have κ_t = λ 1{a_t = STOP} here)"""
    demon: DemonSettings = field(default_factory=DemonSettings)
    """the demon's α, η, λ (Fig. 1's)"""
    epsilon: float = BEHAVIOUR_EPSILON
    """the task behaviour's exploration ε (Fig. 1's)"""
    behaviour_step_size: float = 0.5
    """the task behaviour's Q-learning step size (Fig. 1's)"""
    min_stop_visits: int = 20
    """a state visited with STOP fewer times is left out of the fixed point (θ held at 0)"""
    out_dir: Path = RUNS_DIR / "aliasing"
    """where results.json, focus_stops.csv, trajectory.csv and metadata.json go"""

    def __post_init__(self) -> None:
        check_positive_int("steps_per_surface", self.steps_per_surface)
        check_positive_int("min_stop_visits", self.min_stop_visits)
        check_positive_int("record_every", self.record_every)
        if not 0 < self.epsilon <= 1:
            raise ValueError(f"epsilon must be in (0, 1]; got {self.epsilon!r}")

    def soak(self) -> SoakSettings:
        """The soak's settings whose Fig. 1 stream this study runs."""
        total = 2 * self.steps_per_surface
        return SoakSettings(
            seed=self.seed, learner=self.learner, stream_steps=total, stream_demon=self.demon,
            epsilon=self.epsilon, behaviour_step_size=self.behaviour_step_size,
            memory=MemoryCheckSettings(warmup_steps=0), checkpoint_every=0,
        )  # fmt: skip


@dataclass
class Transitions:
    """One surface's stream: per step the seed's state s_t, a_t, the next state s_{t+1} and
    γ_{t+1} = 1{reading ≠ 0}; and the wheel at each STOP taken in the focus state."""

    states: list[int] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    next_states: list[int] = field(default_factory=list)
    continues: list[bool] = field(default_factory=list)
    focus_stop_wheels: list[WheelState] = field(default_factory=list)


def record_stream(
    settings: AliasingSettings,
) -> tuple[dict[str, Transitions], dict[str, Any], list[dict[str, Any]]]:
    """Run the soak's Fig. 1 stream, with a second demon beside the seed's that sees only the
    velocity level (:data:`DEMON_STATES`); each surface's transitions, both demons' learned
    Q(s, STOP) at each surface's end, and their learned Q at the focus (and Fig. 1) state
    every ``record_every`` steps."""
    run = Fig1Stream(settings.soak())
    demon = settings.demon
    levels = StoppingDemons(
        1, demon.alpha, demon.eta, demon.lam, n_states=N_LEVELS,
        learner=learner_class(settings.learner, stream=True),
    )  # fmt: skip
    learn = run.demons.update
    recorded: dict[str, Transitions] = {s: Transitions() for s in SURFACES}
    here = recorded[SURFACES[0]]

    def update(state: Any, action: Any, b: Any, ticks: Any, next_state: Any) -> Any:
        here.states.append(int(state[0]))
        here.actions.append(int(action[0]))
        here.next_states.append(int(next_state[0]))
        here.continues.append(bool(ticks[0] != 0))
        levels.update(state_level(state), action, b, ticks, state_level(next_state))
        return learn(state, action, b, ticks, next_state)

    run.demons.update = update  # type: ignore[method-assign,assignment]
    learned: dict[str, Any] = {}
    trajectory: list[dict[str, Any]] = []
    chunk = 100_000  # the soak's: one block of action uniforms each
    t = 0
    for surface in SURFACES:
        here = recorded[surface]
        run.wheel.set_surface(surface)
        end = t + settings.steps_per_surface
        for t0 in progress(range(t, end, chunk), desc=f"aliasing {surface}", unit="chunk"):
            uniforms = run.action_rng.random((min(chunk, end - t0), 1))
            for k, uniform in enumerate(uniforms):
                focus = run.level == FOCUS_LEVEL and MODES[(t0 + k) % len(MODES)] == FOCUS_MODE
                before = run.wheel.state if focus else None
                run.step(t0 + k, uniform)
                if before is not None and here.actions[-1] == STOP:
                    here.focus_stop_wheels.append(before)  # already a copy
                if (t0 + k + 1) % settings.record_every == 0:
                    values = run.demons.stop_values()[0]
                    trajectory.append({
                        "step": t0 + k + 1, "surface": surface,
                        "learned_focus": float(values[FOCUS_STATE]),
                        "learned_fig1_state": float(values[FIG1_STATE]),
                        "level_learned_focus": float(levels.stop_values()[0, FOCUS_LEVEL]),
                    })  # fmt: skip
        t = end
        learned[surface] = {
            "seed_states": [float(v) for v in run.demons.stop_values()[0]],
            "level_states": [float(v) for v in levels.stop_values()[0]],
        }
    return recorded, learned, trajectory


def cut_trace_fixed_point(
    states: Any, actions: Any, next_states: Any, continues: Any, lam: float,
    min_stop_visits: int = 1, n_states: int = N_SEED_STATES,
) -> list[Fraction | None]:  # fmt: skip
    """θ*'s STOP block, Q*(s, STOP) per state of ``n_states``, solving A θ* = b (module
    docstring) exactly for r = 1, π = STOP and κ_t = λ 1{a_t = STOP}; None for a state visited
    with STOP fewer than ``min_stop_visits`` times, whose θ is held at 0 as if never visited.

    The features are one-hot (s, a) (the seed's 16 states by default). The STOP block is
    closed: a STOP feature's trace lives only through a run of STOPs (a ROTATE has κ = 0), and
    its δ bootstraps from STOP features alone, so its rows of A hold STOP columns only. A
    state seen once with a STOP that stayed in it reads Q = 1 + Q, with no finite solution:
    ``min_stop_visits`` leaves such rare states out. A singular A is a ValueError."""
    n = len(states)
    if not (len(actions) == len(next_states) == len(continues) == n) or n == 0:
        raise ValueError("states, actions, next_states and continues must be equally long, > 0")
    if not 0 <= lam <= 1:
        raise ValueError(f"lam must be in [0, 1]; got {lam!r}")
    check_positive_int("min_stop_visits", min_stop_visits)
    check_positive_int("n_states", n_states)
    kappa = Fraction(lam)
    trace: dict[int, Fraction] = {}
    a_matrix: dict[tuple[int, int], Fraction] = {}
    b_vector: dict[int, Fraction] = {}
    visits = [0] * n_states
    gamma_t = False
    for s, a, s_next, gamma_next in zip(states, actions, next_states, continues, strict=True):
        s, s_next = int(s), int(s_next)
        if not (0 <= s < n_states and 0 <= s_next < n_states):
            raise ValueError(f"states must be in [0, {n_states}); got {s} and next {s_next}")
        if a != STOP:  # κ_t = 0: no STOP feature's trace survives a ROTATE
            trace, gamma_t = {}, bool(gamma_next)
            continue
        visits[s] += 1
        trace = {j: v * kappa for j, v in trace.items()} if gamma_t and kappa else {}
        trace[s] = trace.get(s, Fraction(0)) + 1
        for j, v in trace.items():
            a_matrix[j, s] = a_matrix.get((j, s), Fraction(0)) + v
            if gamma_next:
                a_matrix[j, s_next] = a_matrix.get((j, s_next), Fraction(0)) - v
            b_vector[j] = b_vector.get(j, Fraction(0)) + v
        gamma_t = bool(gamma_next)
    kept = [s for s in range(n_states) if visits[s] >= min_stop_visits]
    theta = _solve_exact(
        [[a_matrix.get((j, i), Fraction(0)) for i in kept] for j in kept],
        [b_vector[j] for j in kept],
    )
    by_state = dict(zip(kept, theta, strict=True))
    return [by_state.get(s) for s in range(n_states)]


def _solve_exact(matrix: list[list[Fraction]], rhs: list[Fraction]) -> list[Fraction]:
    """x with matrix · x = rhs, by Gauss–Jordan elimination in rationals (exact)."""
    n = len(rhs)
    rows = [[*row, b] for row, b in zip(matrix, rhs, strict=True)]
    for col in range(n):
        pivot = next((r for r in range(col, n) if rows[r][col] != 0), None)
        if pivot is None:
            raise ValueError(
                f"the fixed-point equations are singular (their {col}th unknown): no finite"
                " fixed point, e.g. a state whose every STOP stayed in it; a larger"
                " min_stop_visits leaves rare states out"
            )
        rows[col], rows[pivot] = rows[pivot], rows[col]
        head = rows[col][col]
        rows[col] = [v / head for v in rows[col]]
        for r in range(n):
            if r != col and rows[r][col] != 0:
                factor = rows[r][col]
                rows[r] = [v - factor * p for v, p in zip(rows[r], rows[col], strict=True)]
    return [row[n] for row in rows]


def true_steps(surface: str, wheels: list[WheelState], seed: int) -> list[int]:
    """Per recorded wheel state: the steps to a zero reading with STOP held from it, on
    ``surface`` with its encoder noise (the wheel's own seed ``seed``)."""
    if not wheels:
        return []
    start = WheelState(*(np.concatenate(parts) for parts in zip(*wheels, strict=True)))
    batch = WheelBatch(surface, len(wheels), rng=np.random.default_rng(seed))
    return [int(k) for k in stopping_steps(batch, start)]


def _round(x: Fraction | float | None) -> float | None:
    return None if x is None else round(float(x), 4)


def _fixed_point_summary(
    fixed: list[Fraction | None], learned: list[float], focus: int, truth: list[int]
) -> dict[str, Any]:
    at_focus = fixed[focus]
    finite = [abs(float(v)) for v in fixed if v is not None]
    return {
        "fixed_point_focus": _round(at_focus),
        "fixed_point_stop_values": [_round(v) for v in fixed],
        "fixed_point_largest": _round(max(finite)) if finite else None,
        "learned_focus": _round(learned[focus]),
        "learned_largest": _round(max(abs(v) for v in learned)),
        "fixed_point_over_truth": (
            _round(float(at_focus) / float(np.mean(truth)))
            if truth and at_focus is not None
            else None
        ),
    }


def surface_result(
    surface: str, transitions: Transitions, learned: dict[str, list[float]],
    settings: AliasingSettings, seed: int,
) -> dict[str, Any]:  # fmt: skip
    """One surface: how often a STOP in the focus state stays there, the truth at those
    STOPs, and each demon's fixed point against what it had learned."""
    states = np.asarray(transitions.states)
    actions = np.asarray(transitions.actions)
    next_states = np.asarray(transitions.next_states)
    focus_stop = (states == FOCUS_STATE) & (actions == STOP)
    stays = int(((next_states == FOCUS_STATE) & focus_stop).sum())
    lam, least = settings.demon.lam, settings.min_stop_visits
    seed_fixed = cut_trace_fixed_point(
        transitions.states, transitions.actions, transitions.next_states, transitions.continues,
        lam, least,
    )  # fmt: skip
    level_fixed = cut_trace_fixed_point(
        state_level(states), actions, state_level(next_states), transitions.continues, lam,
        least, n_states=N_LEVELS,
    )  # fmt: skip
    truth = true_steps(surface, transitions.focus_stop_wheels, seed)
    n_stop = int(focus_stop.sum())
    seed_states = _fixed_point_summary(seed_fixed, learned["seed_states"], FOCUS_STATE, truth)
    seed_states["fixed_point_fig1_state"] = _round(seed_fixed[FIG1_STATE])
    seed_states["learned_fig1_state"] = _round(learned["seed_states"][FIG1_STATE])
    return {
        "steps": len(states),
        "focus_visits": int((states == FOCUS_STATE).sum()),
        "focus_stops": n_stop,
        "focus_stop_stays": stays,
        "p_stay": _round(stays / n_stop) if n_stop else None,
        "true_steps_focus_mean": _round(float(np.mean(truth))) if truth else None,
        "true_steps_focus_max": max(truth) if truth else None,
        "seed_states": seed_states,
        "level_states": _fixed_point_summary(
            level_fixed, learned["level_states"], FOCUS_LEVEL, truth
        ),
    }


def main(settings: AliasingSettings) -> dict[str, Any]:
    """Run the stream, solve each surface's fixed point, write data/aliasing/."""
    recorded, learned, trajectory = record_stream(settings)
    out: dict[str, Any] = {
        surface: surface_result(
            surface, recorded[surface], learned[surface], settings, settings.seed + k
        )
        for k, surface in enumerate(SURFACES)
    }
    largest = largest_stream_answer()
    out |= {
        "largest_true_answer": largest,
        "twice_largest_true_answer": 2 * largest,
        "fixed_point_beyond_twice_largest_answer": {
            states: [
                s for s in SURFACES if (out[s][states]["fixed_point_largest"] or 0) > 2 * largest
            ]
            for states in DEMON_STATES
        },
        "settings": settings_record(settings),
        "selection": selection_record(
            [],
            {},
            "nothing is tuned: every setting is Fig. 1's or the soak's, or fixed below",
            {},
            fixed=FIXED,
            reported_seeds=[settings.seed],
        ),
        "reported_seeds": [settings.seed],
    }
    rows = [
        {"surface": surface, "state": s, "action": a, "next_state": n, "continues": int(c)}
        for surface in SURFACES
        for s, a, n, c in zip(
            recorded[surface].states, recorded[surface].actions,
            recorded[surface].next_states, recorded[surface].continues, strict=True,
        )
        if s == FOCUS_STATE and a == STOP
    ]  # fmt: skip
    tables = {"focus_stops.csv": pd.DataFrame(rows), "trajectory.csv": pd.DataFrame(trajectory)}
    write_run_outputs(settings, "aliasing", out, tables, seed=settings.seed)
    for surface in SURFACES:
        r = out[surface]
        for states in DEMON_STATES:
            d = r[states]
            print(f"{surface:<10} {states:<12} P(stay) {r['p_stay']}: fixed point "
                  f"{d['fixed_point_focus']} steps (largest {d['fixed_point_largest']}), truth "
                  f"{r['true_steps_focus_mean']}, learned {d['learned_focus']}")  # fmt: skip
    return out


def console(args: list[str] | None = None) -> None:
    """``python -m experiments.aliasing``: parse the command line (``args``) and run."""
    main(command_line(AliasingSettings, "python -m experiments.aliasing", args))
