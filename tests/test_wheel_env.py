"""Tests of the Gymnasium wrapper ``horde/Wheel-v0``."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

import horde  # noqa: F401  (registers horde/Wheel-v0)
from horde.robot import wheel as W
from horde.robot.truth import empirical_stopping_steps
from horde.robot.wheel_env import ROTATE, STOP, WheelEnv


def _rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [(int(obs["ticks"][0]), obs["level"], info["wheel_speed"])]
    for a in actions:
        obs, r, _term, _trunc, info = env.step(a)
        out.append((int(obs["ticks"][0]), obs["level"], info["wheel_speed"], r))
    return out


@pytest.mark.parametrize("surface", sorted(W.SURFACES))
def test_check_env_passes(surface):
    check_env(WheelEnv(surface=surface, noise=0.05), skip_render_check=True)


def test_make_builds_on_named_surface_with_contract():
    env = gym.make("horde/Wheel-v0", surface="suspended")
    assert env.action_space == gym.spaces.Discrete(2)
    assert (STOP, ROTATE) == (0, 1)
    obs, info = env.reset(seed=0)
    assert info["surface"] == "suspended" and info["wheel_speed"] == 0.0
    assert set(obs) == {"ticks", "level", "desired_mode"}
    for _ in range(30):
        obs, _, _, _, info = env.step(ROTATE)
    assert info["wheel_speed"] == pytest.approx(W.make_params("suspended").free_speed_rad_s)
    assert obs["level"] == 7 and info["current"] > 0.0


def test_same_seed_same_trajectory_and_randomness_from_reset():
    actions = [ROTATE] * 20 + [STOP] * 20 + [ROTATE] * 5
    a = _rollout(WheelEnv(noise=0.2), 11, actions)
    b = _rollout(WheelEnv(noise=0.2), 11, actions)
    c = _rollout(WheelEnv(noise=0.2), 12, actions)
    assert a == b
    assert a != c  # noise draws come from the seeded np_random


def test_reward_follows_desired_mode_and_observation_shows_it():
    env = WheelEnv(rotate_steps=3, stop_steps=2)
    obs, _ = env.reset(seed=0)
    modes, rewards = [], []
    for a in [ROTATE, ROTATE, STOP, STOP, STOP, ROTATE, STOP]:
        modes.append(obs["desired_mode"])
        obs, r, _, _, _ = env.step(a)
        rewards.append(r)
    assert modes == [1, 1, 1, 0, 0, 1, 1]
    assert rewards == [1.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0]


def test_set_surface_mid_run_changes_the_physics():
    env = gym.make("horde/Wheel-v0", surface="wood")
    env.reset(seed=0)
    for _ in range(30):
        env.step(ROTATE)
    env.unwrapped.set_surface("suspended")
    _, _, _, _, info = env.step(ROTATE)
    assert info["surface"] == "suspended"
    for _ in range(40):
        _, _, _, _, info = env.step(ROTATE)
    assert info["wheel_speed"] == pytest.approx(W.make_params("suspended").free_speed_rad_s)
    with pytest.raises(ValueError, match="surface"):
        env.unwrapped.set_surface("ice")


def test_env_matches_the_batched_core():
    env = WheelEnv(surface="carpet", stop_mode="brake")
    env.reset(seed=0)
    params = W.make_params("carpet", stop_mode="brake")
    state = W.rest_state(1)
    for a in [ROTATE] * 10 + [STOP] * 10:
        obs, _, _, _, info = env.step(a)
        state, ticks = W.step(params, state, a)
        assert obs["ticks"][0] == ticks[0] and info["wheel_speed"] == state.wheel_speed[0]


def test_stop_counts_match_empirical_stopping_steps():
    env = WheelEnv(surface="wood")
    env.reset(seed=0)
    for _ in range(50):
        env.step(ROTATE)
    k = 0
    while True:
        k += 1
        obs, *_ = env.step(STOP)
        if obs["ticks"][0] == 0:
            break
    want = empirical_stopping_steps("wood", n_seeds=1).mean
    assert abs(k - want) <= 1  # differs only through the encoder phase at the STOP


def test_truncation_and_bad_arguments():
    env = WheelEnv(max_episode_steps=3)
    env.reset(seed=0)
    assert [env.step(ROTATE)[3] for _ in range(3)] == [False, False, True]
    with pytest.raises(ValueError, match="action"):
        env.step(2)
    with pytest.raises(ValueError, match="surface"):
        WheelEnv(surface="ice")
    with pytest.raises(ValueError, match="control_period"):
        WheelEnv(control_period=0.0)
    with pytest.raises(ValueError, match="stop_mode"):
        WheelEnv(stop_mode="reverse")
    env.reset(seed=0, options={"surface": "carpet"})
    assert env.surface.name == "carpet"


def test_step_before_reset_raises_like_gymnasiums_order_enforcer():
    env = WheelEnv()
    with pytest.raises(gym.error.ResetNeeded, match=r"before calling env\.reset\(\)"):
        env.step(ROTATE)
    wrapped = gym.make("horde/Wheel-v0")
    with pytest.raises(gym.error.ResetNeeded):
        wrapped.step(ROTATE)
    env.reset(seed=0)
    env.step(STOP)  # fine once reset


def test_without_gymnasium_horde_imports_and_the_env_names_the_extra() -> None:
    code = (
        "import sys; sys.modules['gymnasium'] = None\n"
        "import horde\n"
        "assert horde.WheelBatch('wood', 1).batch_size == 1\n"
        "try:\n"
        "    horde.WheelEnv\n"
        "except ImportError as err:\n"
        "    print(err)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "pip install 'horde[gym]'" in out.stdout
