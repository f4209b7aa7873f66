"""Checkpoints of the true online learners (TrueOnlineGQLambda, AutostepGQLambda): a learner,
a horde and a stream stopped at step k and resumed continue bit for bit, and a file that is
broken or of another learner is a ValueError naming it."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike

from experiments.common.stream import DemonSettings, Phase, StreamCheckpoint, run_stream
from horde import checkpoint
from horde.features import OneHotStateAction
from horde.horde import Horde
from horde.learners.autostep import AutostepGQLambda
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from horde.questions import ConstantPolicy, discounted_return_question, stopping_time_question
from horde.sparse import SparseFeatures
from tests.test_checkpoint import _transitions
from tests.test_stream_checkpoint import Interrupt, StopAt

D, N = 3, 8
Learner = TrueOnlineGQLambda | AutostepGQLambda


def _autostep(
    n_demons: int, n_features: int, alpha: ArrayLike, eta: ArrayLike, lam: ArrayLike, **kw: Any
) -> AutostepGQLambda:
    """Autostep with step sizes that move (μ > 0, a short τ) and one demon under a ceiling."""
    return AutostepGQLambda(
        n_demons,
        n_features,
        alpha,
        eta,
        lam,
        mu=0.05,
        tau=50.0,
        alpha_max=[0.3] + [np.inf] * (n_demons - 1),
        **kw,
    )


def _true_online(*args: Any, **kw: Any) -> TrueOnlineGQLambda:
    return TrueOnlineGQLambda(*args, **kw)


LEARNERS: dict[str, Callable[..., Learner]] = {"true_online": _true_online, "autostep": _autostep}


def _learner(kind: str, backend: str = "numba") -> Learner:
    return LEARNERS[kind](D, N, [0.05, 0.1, 0.03], 0.5, 0.8, backend=backend)


def _stream(n: int, seed: int = 0) -> list[tuple[Any, ...]]:
    """Updates with dense and sparse features, ρ, γ and the rewards varying per demon."""
    rng = np.random.default_rng(seed)
    out = []
    for t in range(n):
        phi: Any = rng.random(N) * (rng.random(N) < 0.5)
        phi_bar: Any = rng.random((D, N)) * 0.4
        if t % 3 == 0:
            phi = SparseFeatures(rng.choice(N, 3, replace=False), rng.random(3), N)
        args = (rng.random(D) * 2, rng.normal(size=D), rng.normal(size=D), rng.random(D) * 0.95)
        out.append((phi, *args, phi_bar))
    return out


def _assert_same_state(got: Learner, want: Learner) -> None:
    """Every array an update reads (and the counters), bit for bit."""
    got_state, want_state = got.get_state(), want.get_state()
    assert got_state.keys() == want_state.keys()
    for key, value in want_state.items():
        assert got_state[key].tobytes() == value.tobytes(), key
    assert got.steps == want.steps


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("kind", list(LEARNERS))
def test_a_learner_stopped_at_step_k_resumes_bit_for_bit(
    tmp_path: Path, kind: str, backend: str
) -> None:
    stream, k = _stream(160), 97
    straight = _learner(kind, backend)
    deltas = [straight.update(*args) for args in stream]

    first = _learner(kind, backend)
    for args in stream[:k]:
        first.update(*args)
    state = first.get_state()
    assert np.abs(state["theta_change"]).max() > 0 and np.abs(state["e_w"]).max() > 0
    if kind == "autostep":  # the step sizes, h and v have moved away from their start
        assert (state["step_size"] != 0.05).any() and np.abs(state["h"]).max() > 0
        assert np.abs(state["v"]).max() > 0
    path = checkpoint.save(first, tmp_path / "learner.npz")
    loaded = checkpoint.load(path)
    in_memory = type(first)(**first.settings())  # type: ignore[arg-type]
    in_memory.set_state(first.get_state())
    _assert_same_state(loaded, first)
    for resumed in (loaded, in_memory):
        assert type(resumed) is type(first) and resumed.backend == backend
        resumed_deltas = [resumed.update(*args) for args in stream[k:]]
        assert np.array(resumed_deltas).tobytes() == np.array(deltas[k:]).tobytes()
        _assert_same_state(resumed, straight)
        for ord in (1, 2, np.inf):
            got, want = resumed.last_theta_change_norm(ord), straight.last_theta_change_norm(ord)
            assert got.tobytes() == want.tobytes()


@pytest.mark.parametrize("kind", list(LEARNERS))
def test_the_state_and_the_file_hold_every_array_and_setting(tmp_path: Path, kind: str) -> None:
    learner = _learner(kind)
    for args in _stream(5):
        learner.update(*args)
    rows = ["theta", "w", "e", "e_bar", "e_w", "theta_change"]
    rows += ["step_size", "h", "v"] if kind == "autostep" else []
    assert list(learner.get_state()) == [*rows, "gamma_t", "norms", "steps"]
    for name in rows:  # each key is the array of the same name, not another
        assert learner.get_state()[name].tobytes() == getattr(learner, name).tobytes(), name
    header, arrays = checkpoint._read(checkpoint.save(learner, tmp_path / "l.npz"))
    assert header["version"] == checkpoint.VERSION == 4
    assert header["kind"] == type(learner).__name__
    assert header["parts"] == {"state": {"steps": 5}}
    assert sorted(arrays) == sorted(f"state/{k}" for k in [*rows, "gamma_t", "norms"])
    settings: dict[str, Any] = learner.settings()
    assert sorted(settings) == sorted(header["settings"])
    assert type(learner)(**settings).settings().keys() == settings.keys()


@pytest.mark.parametrize("kind", list(LEARNERS))
def test_a_broken_file_or_another_learner_is_a_value_error_naming_the_file(
    tmp_path: Path, kind: str
) -> None:
    learner = _learner(kind)
    for args in _stream(20):
        learner.update(*args)
    path = checkpoint.save(learner, tmp_path / "good.npz")
    whole = path.read_bytes()
    theta_at = whole.find(learner.theta.tobytes()[:16])
    assert theta_at > 0
    flipped = bytearray(whole)
    flipped[theta_at + 5] ^= 0x04
    cls = type(learner)
    for name, content, match in [
        ("half.npz", whole[: len(whole) // 2], "not a readable|truncated|corrupt"),
        ("empty.npz", b"", "not a readable|truncated|corrupt|not a horde"),
        ("flipped.npz", bytes(flipped), "(truncated or )?corrupt"),
    ]:
        (tmp_path / name).write_bytes(content)
        with pytest.raises(ValueError, match=rf"{re.escape(name)}: ({match})"):
            checkpoint.load(tmp_path / name)
    other = AutostepGQLambda if cls is TrueOnlineGQLambda else TrueOnlineGQLambda
    for wrong in (other(D, N, [0.05, 0.1, 0.03], 0.5, 0.8), GQLambda(D, N, 0.1, 0.5, 0.8)):
        name = type(wrong).__name__
        with pytest.raises(
            ValueError,
            match=rf"good\.npz: a checkpoint of a '{cls.__name__}', "
            rf"not of '{name}'",
        ):
            checkpoint.restore(wrong, path)
    before, differs = (LEARNERS[kind](D, N, [0.05, 0.1, 0.04], 0.5, 0.8) for _ in range(2))
    alpha_differs = "alpha[2]: 0.03 in the file, 0.04 here"
    with pytest.raises(ValueError, match=rf"good\.npz: .*{re.escape(alpha_differs)}"):
        checkpoint.restore(differs, path)
    _assert_same_state(differs, before)  # a refused file changes nothing
    if kind == "autostep":
        slower = AutostepGQLambda(
            D, N, [0.05, 0.1, 0.03], 0.5, 0.8, mu=0.05, tau=60.0, alpha_max=[0.3, np.inf, np.inf]
        )
        with pytest.raises(ValueError, match=r"good\.npz: .*tau\[0\]: 50.0 in the file, 60.0"):
            checkpoint.restore(slower, path)


@pytest.mark.parametrize("kind", list(LEARNERS))
def test_a_state_that_does_not_fit_is_refused_and_changes_nothing(kind: str) -> None:
    learner = _learner(kind)
    for args in _stream(10):
        learner.update(*args)
    state, before = learner.get_state(), _learner(kind)
    before.set_state(state)
    bad_cases: list[tuple[dict[str, Any], str]] = [
        ({k: v for k, v in state.items() if k != "e_w"}, "state must have keys"),
        (state | {"e": np.zeros((D, N + 1))}, r"state\['e'\] must have shape"),
        (state | {"w": np.full((D, N), np.nan)}, r"state\['w'\] must be finite"),
        (state | {"gamma_t": np.full(D, 1.5)}, r"state\['gamma_t'\] must be in \[0, 1\]"),
        (state | {"steps": np.array(-1)}, r"state\['steps'\] must be an int >= 0"),
    ]
    if kind == "autostep":
        bad_cases.append((state | {"step_size": np.zeros((D, N))}, "step_size'] must be > 0"))
        bad_cases.append((state | {"v": np.full((D, N), -1.0)}, r"v'\] must be >= 0"))
    for bad, match in bad_cases:
        with pytest.raises(ValueError, match=match):
            learner.set_state(bad)
        _assert_same_state(learner, before)


# --- a horde built with each learner -------------------------------------------------------------
def _horde(kind: str) -> Horde:
    questions = [
        stopping_time_question(lambda obs: obs[0] != 0),
        discounted_return_question(lambda obs: float(obs[0]), 0.9, ConstantPolicy([0.5, 0.5])),
        discounted_return_question(lambda obs: float(obs[0] == 3), 0.5, ConstantPolicy([0.2, 0.8])),
    ]
    features = OneHotStateAction((4,), 2)
    return Horde(features, questions, alpha=0.1, eta=0.3, lam=0.8, learner=LEARNERS[kind])


@pytest.mark.parametrize("kind", list(LEARNERS))
def test_a_horde_with_each_learner_saves_and_restores_bit_for_bit(
    tmp_path: Path, kind: str
) -> None:
    stream, k = _transitions(3, 200), 120
    straight = _horde(kind)
    for step in stream:
        straight.step(*step)
    first = _horde(kind)
    for step in stream[:k]:
        first.step(*step)
    path = checkpoint.save(first, tmp_path / "horde.npz")
    header, _ = checkpoint._read(path)
    learner_class = header["settings"]["learner_class"]
    assert header["kind"] == "Horde" and learner_class == type(first.learner).__name__
    resumed = _horde(kind)
    checkpoint.restore(resumed, path)
    _assert_same_state(resumed.learner, first.learner)
    for step in stream[k:]:
        resumed.step(*step)
    _assert_same_state(resumed.learner, straight.learner)
    other = "autostep" if kind == "true_online" else "true_online"
    with pytest.raises(ValueError, match=r"horde\.npz: .* other settings \(learner\."):
        checkpoint.restore(_horde(other), path)
    with pytest.raises(
        ValueError, match=r"horde\.npz: a checkpoint of a 'Horde', not of a learner"
    ):
        checkpoint.load(path)


# --- a stream run with each learner ---------------------------------------------------------------
PHASES = [Phase("wood", 150), Phase("suspended", 100)]
DEMON = DemonSettings(alpha=0.1, eta=0.01, lam=0.9)


@pytest.mark.parametrize("kind", list(LEARNERS))
def test_a_stream_with_each_learner_stopped_and_resumed_equals_one_never_stopped(
    tmp_path: Path, kind: str
) -> None:
    from horde.robot.behaviours import TaskQLearning

    def run(stop_at: int | None, ckpt: StreamCheckpoint | None = None) -> Any:
        return run_stream(
            TaskQLearning(epsilon=0.1),
            PHASES,
            2,
            7,
            DEMON,
            observers=[StopAt(stop_at)],
            learner=LEARNERS[kind],
            checkpoint=ckpt,
        ).learner

    straight = run(None)
    ckpt = StreamCheckpoint(tmp_path / "stream.npz", every=40)
    with pytest.raises(Interrupt):
        run(190, ckpt)  # the last save, before step 160, is in the second phase
    assert ckpt.path.exists()
    resumed = run(None, ckpt)
    assert type(resumed) is type(straight)
    _assert_same_state(resumed, straight)
    assert not ckpt.path.exists()
