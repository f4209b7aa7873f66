"""The one stream loop: its hooks (features, learner, observers, extra curiosity, divergence)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from experiments.common.stream import (
    DemonSettings,
    DivergenceGuard,
    Phase,
    StreamObserver,
    StreamStep,
    record_stream,
    run_stream,
)
from experiments.curiosity.run import Distractors
from horde.learners.gq import GQLambda
from horde.robot.behaviours import Alternation, TaskQLearning
from horde.robot.encoding import N_LEVELS, seed_state

PHASES = [Phase("wood", 120), Phase("suspended", 80)]


def test_the_record_holds_each_step_and_the_wheel_state_before_it() -> None:
    rec = record_stream(TaskQLearning(), PHASES, 4, seed=7)
    assert rec.action.shape == (200, 4) and rec.stop_values.shape == (200, 4, 16)
    assert rec.surface == ["wood"] * 120 + ["suspended"] * 80
    np.testing.assert_array_equal(rec.state, 2 * rec.level + rec.mode)
    np.testing.assert_array_equal(rec.rho, (rec.action == 0) / rec.behaviour_probability)
    before = rec.before()
    np.testing.assert_array_equal(before.wheel_speed[1:], rec.wheel_speed[:-1])
    assert np.all(before.wheel_speed[0] == 0.0)
    np.testing.assert_array_equal(rec.before(5).current, rec.current[4])
    again = record_stream(TaskQLearning(), PHASES, 4, seed=7)
    np.testing.assert_array_equal(again.stop_values, rec.stop_values)


def test_distractors_add_to_curiosity_but_not_to_the_stop_demon() -> None:
    phases = [Phase("wood", 100)]
    demon = DemonSettings(alpha=0.1, eta=0.0, lam=0.9)
    clean = record_stream(Alternation(3), phases, 3, seed=1, demon=demon)
    noisy = record_stream(
        Alternation(3), phases, 3, seed=1, demon=demon, curiosity_sources=[Distractors(2, demon)]
    )
    # a fixed behaviour ignores r_c, so the stop demon sees the same stream
    np.testing.assert_array_equal(clean.stop_values, noisy.stop_values)
    assert np.all(noisy.curiosity >= clean.curiosity)
    assert noisy.curiosity[50:].mean() > clean.curiosity[50:].mean() + 0.01


def test_divergence_is_recorded_and_the_weights_reset() -> None:
    guard = DivergenceGuard(0.5)
    rec = record_stream(
        TaskQLearning(), [Phase("wood", 100)], 2, seed=0, demon=DemonSettings(0.1, 0.0, 0.9),
        divergence=guard,
    )  # fmt: skip
    assert np.all(guard.diverged_at >= 0)
    assert np.all(np.abs(rec.stop_values) <= 0.5)  # a row past the bound is reset to 0
    with pytest.raises(ValueError, match="bound"):
        DivergenceGuard(0.0)


class _DoubleLevels:
    """A 32-state encoding: level × mode × (reading odd), to test a custom representation."""

    n_states = 2 * N_LEVELS * 2

    def encode(self, reading: Any, level: Any, mode: Any, previous_action: Any) -> Any:
        return 2 * seed_state(level, mode) + (np.asarray(reading) % 2)


class _Counter(StreamObserver):
    def __init__(self) -> None:
        self.steps: list[int] = []
        self.speeds: list[float] = []
        self.phases: list[str] = []

    def on_step(self, step: StreamStep) -> None:
        self.steps.append(step.t)
        self.speeds.append(float(step.before.wheel_speed[0]))
        assert step.demon_state.max() < 32 and step.surface in ("wood", "suspended")

    def on_phase_end(self, index: int, phase: Phase, behaviour: Any) -> None:
        self.phases.append(phase.surface)


def test_custom_features_learner_and_observer_plug_in() -> None:
    made: list[GQLambda] = []

    def learner(n_demons: int, n_features: int, alpha: Any, eta: Any, lam: Any) -> GQLambda:
        made.append(GQLambda(n_demons, n_features, alpha, eta, lam, backend="numpy"))
        return made[-1]

    counter = _Counter()
    demons = run_stream(
        TaskQLearning(), PHASES, 2, seed=3, features=_DoubleLevels(), learner=learner,
        observers=[counter],
    )  # fmt: skip
    assert demons.learner is made[0] and made[0].theta.shape == (2, 64)
    assert counter.steps == list(range(200)) and counter.phases == ["wood", "suspended"]
    assert max(counter.speeds) > 10.0  # the observer sees the physical state
    assert np.any(demons.stop_values() != 0.0)


def test_a_stream_needs_phases() -> None:
    with pytest.raises(ValueError, match="phases"):
        run_stream(TaskQLearning(), [], 1, seed=0)
