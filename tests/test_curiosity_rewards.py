"""experiments.curiosity.rewards: r_c from introspective (Autostep) demons (issue 22)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

import experiments.curiosity.run as runs
import experiments.curiosity.settings as cs
from experiments.common.stream import DemonSettings, Phase, StreamRecord, record_stream
from experiments.curiosity.rewards import REWARDS, IntrospectiveCuriosity, IntrospectiveDemon
from horde.robot.behaviours import CuriosityQLearning
from horde.robot.encoding import state_action_index

SHORT = cs.RunSettings(batch_size=3, wood_steps=150, suspended_steps=150, min_hold_steps=20,
                       behaviour="curiosity_q")  # fmt: skip
PHASES = [Phase("wood", 150), Phase("suspended", 100)]
DEMON = DemonSettings()


def _record(**kwargs: Any) -> StreamRecord:
    behaviour = CuriosityQLearning(weight=1.0, curiosity_scale=IntrospectiveDemon().alpha0)
    return record_stream(behaviour, PHASES, 3, 5, DEMON, **kwargs)


def test_eq1_from_the_introspective_twin_is_eq1_of_an_autostep_demon_and_judges_none() -> None:
    """Without distractors, eq1_autostep is ‖Δθ‖₂ of the Autostep twin: exactly the r_c of a
    stream whose own demon is Autostep, so the robots act alike step for step (a curiosity
    learner acts on r_c, so any difference in r_c would show in the actions). The judged demon
    stays the fixed-α one: its values are those of the fixed-α demon under these actions."""
    demon = IntrospectiveDemon()
    own = _record(learner=demon.learner)
    twin = _record(curiosity_reward=IntrospectiveCuriosity("eq1_autostep", 0, demon, 0.0))
    for name in ("action", "behaviour_probability", "level", "ticks", "rho"):
        np.testing.assert_array_equal(getattr(twin, name), getattr(own, name), err_msg=name)
    assert not np.array_equal(twin.stop_values, own.stop_values)  # judged: fixed α, not Autostep
    assert np.abs(twin.stop_values).max() > 0


@pytest.mark.parametrize("reward", [r for r in REWARDS if r != "eq1_fixed"])
def test_every_reward_drives_a_run_and_the_distractors_enter_it(reward: str) -> None:
    clean = runs.run(dataclasses.replace(SHORT, reward=reward), 3)
    fooled = runs.run(dataclasses.replace(SHORT, reward=reward, condition="distractors"), 3)
    for result in (clean, fooled):
        assert result["diverged_at"] == [-1, -1, -1]
        for phase in cs.PHASES:
            assert all(np.isfinite(e) for e in result[phase]["all_states"]["mean_error"])
    assert clean != fooled  # the distractors' columns change r_c, so the behaviour
    assert clean != runs.run(SHORT, 3)  # and the reward is not the fixed-α demon's Eq. 1


def test_the_distractors_are_columns_of_the_reward() -> None:
    reward = IntrospectiveCuriosity("bayesian_surprise", 4, IntrospectiveDemon(), 0.0)
    reward.start(3, 32, np.random.default_rng(0))
    state = reward.get_state()
    assert state["reward/mean"].shape == (3, 5)  # 1 time-to-stop demon + 4 distractors
    assert reward._distractors is not None and reward._distractors.theta.shape == (12, 32)


def test_bad_rewards_and_settings_are_named() -> None:
    with pytest.raises(ValueError, match="reward must be one of"):
        cs.RunSettings(reward="novelty")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="eq1_fixed is the stream's own r_c"):
        IntrospectiveCuriosity("eq1_fixed", 0, IntrospectiveDemon(), 0.0)
    with pytest.raises(ValueError, match="n_distractors must be >= 0"):
        IntrospectiveCuriosity("eq1_autostep", -1, IntrospectiveDemon(), 0.0)
    with pytest.raises(ValueError, match="mu must be"):
        IntrospectiveDemon(mu=-0.1)


def test_the_default_scale_follows_the_step_size_behind_the_reward() -> None:
    assert SHORT.r_c_scale == DEMON.alpha  # eq1_fixed: the fixed demon's α
    assert dataclasses.replace(SHORT, reward="eq1_autostep").r_c_scale == 0.02  # α₀
    assert dataclasses.replace(SHORT, reward="unexpected_demon_error").r_c_scale == 1.0
    assert (
        dataclasses.replace(SHORT, reward="error_reduction", curiosity_scale=0.5).r_c_scale == 0.5
    )


def test_each_robots_distractors_learn_from_that_robots_steps_only() -> None:
    """Distractor k of robot b is row b·K + k of the distractors' learner, and it learns only
    from robot b's steps (an action value learns at the action taken; γ = 0 leaves no trace):
    its nonzero weights sit at robot b's own visited (state, action) features. Robots mixed up
    (tiled rather than repeated) fail."""
    k = 2
    reward = IntrospectiveCuriosity("error_reduction", k, IntrospectiveDemon(), 0.0)
    rec = _record(curiosity_reward=reward)
    theta = reward._distractors.theta if reward._distractors is not None else None
    assert theta is not None and theta.shape[0] == 3 * k
    visited = [
        set(state_action_index(rec.state[:, b], rec.action[:, b]).tolist()) for b in range(3)
    ]
    assert len({frozenset(v) for v in visited}) > 1  # the robots differ, so a mix-up shows
    for b in range(3):
        for row in range(b * k, (b + 1) * k):
            learnt = set(np.flatnonzero(theta[row]).tolist())
            assert learnt and learnt <= visited[b], (b, row)


def test_the_pure_curiosity_q_learner_ignores_the_scale_of_r_c() -> None:
    """Its Q starts at 0 and r_c is its only reward, so dividing r_c by any c > 0 divides every
    Q-value by c and leaves every greedy action as it was: the introspective study's three
    scale factors give curiosity_q the same run (its selection then keeps the factor 1, the
    tie rule's). The blend, which adds the task reward, does depend on the scale."""
    out = {}
    for behaviour in ("curiosity_q", "blend_25"):
        for scale in (0.25, 4.0):
            s = dataclasses.replace(SHORT, behaviour=behaviour, reward="error_reduction",
                                    curiosity_scale=scale)  # fmt: skip
            out[behaviour, scale] = runs.run(s, 3)
    for phase in cs.PHASES:
        q = [out["curiosity_q", c][phase]["stop_fraction"] for c in (0.25, 4.0)]
        assert q[0] == q[1]
        blend = [out["blend_25", c][phase]["stop_fraction"] for c in (0.25, 4.0)]
        assert blend[0] != blend[1]
