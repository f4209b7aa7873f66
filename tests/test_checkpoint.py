"""Checkpoints: bit-exact resumes, refused pickles, and every bad file named."""

from __future__ import annotations

import json
import pickle
import zipfile
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from horde import checkpoint
from horde.features import OneHotStateAction
from horde.horde import Horde
from horde.learners.gq import GQLambda
from horde.questions import (
    ConstantPolicy,
    DeterministicPolicy,
    Policy,
    Question,
    constant,
    discounted_return_question,
    stopping_time_question,
)
from horde.sparse import SparseFeatures

N_FEATURES = 12


def _learner_stream(seed: int, n: int, sparse: bool, d: int = 3) -> list[tuple[Any, ...]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        if sparse:
            phi: Any = SparseFeatures(rng.integers(0, N_FEATURES, 2), None, N_FEATURES)
            phi_bar: Any = SparseFeatures(
                rng.integers(0, N_FEATURES, 3), rng.random(3) / 3, N_FEATURES
            )
        else:
            phi = rng.normal(size=N_FEATURES)
            phi_bar = rng.normal(size=(d, N_FEATURES)) * 0.3
        rho = rng.random(d) * 2
        out.append((phi, rho, rng.normal(size=d), rng.normal(size=d), rng.random(d), phi_bar))
    return out


def _learner(lam: float, backend: str = "numba") -> GQLambda:
    return GQLambda(3, N_FEATURES, alpha=[0.05, 0.1, 0.02], eta=0.5, lam=lam, backend=backend)


@pytest.mark.parametrize(
    ("sparse", "lam", "backend"),
    [(False, 0.9, "numba"), (True, 0.9, "numba"), (True, 0.0, "numba"), (False, 0.7, "numpy")],
)
def test_a_loaded_learner_resumes_bit_for_bit(
    tmp_path: Path, sparse: bool, lam: float, backend: str
) -> None:
    stream = _learner_stream(0, 120, sparse)
    straight = _learner(lam, backend)
    deltas = [straight.update(*args) for args in stream]

    first = _learner(lam, backend)
    for args in stream[:70]:
        first.update(*args)
    path = first.save(tmp_path / "learner.npz")
    resumed = GQLambda.load(path)
    assert resumed.steps == 70 and resumed.backend == backend
    np.testing.assert_array_equal(resumed.alpha, first.alpha)
    resumed_deltas = [resumed.update(*args) for args in stream[70:]]
    for name in ("theta", "w", "e"):
        np.testing.assert_array_equal(getattr(resumed, name), getattr(straight, name))
    np.testing.assert_array_equal(np.array(resumed_deltas), np.array(deltas[70:]))
    np.testing.assert_array_equal(
        resumed.last_theta_change_norm(1), straight.last_theta_change_norm(1)
    )
    assert resumed.steps == straight.steps == 120


def test_a_checkpoint_holds_the_last_step_curiosity(tmp_path: Path) -> None:
    learner = _learner(0.5)
    for args in _learner_stream(1, 5, False):
        learner.update(*args)
    loaded = GQLambda.load(learner.save(tmp_path / "c.npz"))
    np.testing.assert_array_equal(
        loaded.last_theta_change_norm(2), learner.last_theta_change_norm(2)
    )


class LeanPolicy(Policy):
    """A state-dependent target policy: mostly STOP in odd states, mostly ROTATE in even."""

    n_actions = 2

    def probabilities(self, observation: Any) -> np.ndarray:
        return np.array([0.8, 0.2]) if observation[0] % 2 else np.array([0.3, 0.7])


def _questions(gamma: float = 0.9) -> list[Question]:
    return [
        stopping_time_question(lambda obs: obs[0] != 0),
        discounted_return_question(lambda obs: float(obs[0]), gamma, ConstantPolicy([0.5, 0.5])),
        discounted_return_question(lambda obs: float(obs[0] == 3), 0.5, LeanPolicy(), "lean"),
        Question(constant(0.5), constant(2.0), constant(0.8), DeterministicPolicy(1, 2), "mixed"),
    ]


def _horde(questions: list[Question] | None = None, **kw: Any) -> Horde:
    settings: dict[str, Any] = dict(alpha=0.1, eta=0.3, lam=0.8) | kw
    return Horde(OneHotStateAction((4,), 2), questions or _questions(), **settings)


def _transitions(seed: int, n: int) -> list[tuple[tuple[int], int, float, tuple[int]]]:
    rng = np.random.default_rng(seed)
    states = rng.integers(0, 4, n + 1)
    out = []
    for t in range(n):
        p = 0.3 if states[t] % 2 else 0.8
        a = int(rng.random() < p)
        out.append(((int(states[t]),), a, p if a else 1 - p, (int(states[t + 1]),)))
    return out


def _grouped_horde() -> Horde:
    """A horde whose learner shares a trace between the demons of one policy and one γ."""
    questions = [
        discounted_return_question(lambda obs: float(obs[0]), 0.9, LeanPolicy(), "a"),
        discounted_return_question(lambda obs: float(obs[0] == 3), 0.9, LeanPolicy(), "b"),
        Question(constant(0.5), constant(2.0), constant(0.8), DeterministicPolicy(1, 2), "c"),
    ]
    learner = partial(GQLambda, trace_groups=["lean", "lean", "stop"])
    return Horde(OneHotStateAction((4,), 2), questions, alpha=0.1, lam=0.8, learner=learner)


@pytest.mark.parametrize("make", [_horde, _grouped_horde])
def test_a_restored_horde_resumes_bit_for_bit(tmp_path: Path, make: Callable[[], Horde]) -> None:
    stream = _transitions(0, 300)
    straight = make()
    steps = [straight.step(*t) for t in stream]

    first = make()
    for t in stream[:150]:
        first.step(*t)
    path = first.save(tmp_path / "horde.npz")
    del first
    resumed = make()  # a fresh process would build it the same way
    resumed.restore(path)
    resumed_steps = [resumed.step(*t) for t in stream[150:]]
    for name in ("theta", "w", "e"):
        assert getattr(resumed.learner, name).tobytes() == getattr(straight.learner, name).tobytes()
    for a, b in zip(resumed_steps, steps[150:], strict=True):
        assert a.delta.tobytes() == b.delta.tobytes()
        assert a.curiosity == b.curiosity
    np.testing.assert_array_equal(resumed.predict((2,), 0), straight.predict((2,), 0))


@pytest.mark.parametrize(
    ("other", "match"),
    [
        (lambda: _horde(_questions()[:3]), "'n_demons' differs"),
        (
            lambda: _horde(
                [
                    *_questions()[:3],
                    Question(
                        constant(0.5),
                        constant(2.0),
                        constant(0.8),
                        DeterministicPolicy(1, 2),
                        "renamed",
                    ),
                ]
            ),
            r"'question_names' differs: the checkpoint has 'mixed' at index 3",
        ),
        (lambda: _horde(_questions(gamma=0.95)), r"'constant_gamma' differs.*index 1"),
        (
            lambda: Horde(OneHotStateAction((5,), 2), _questions(), alpha=0.1, eta=0.3, lam=0.8),
            "'n_features' differs",
        ),
        (lambda: _horde(alpha=0.2), r"learner setting 'alpha' differs: the checkpoint has 0.1"),
        (lambda: _horde(lam=0.0), "learner setting 'lam' differs"),
        (lambda: _horde(norm=1), "'norm' differs"),
        (lambda: _horde(backend="numpy"), "learner setting 'backend' differs"),
    ],
)
def test_restoring_into_a_different_horde_names_the_file_and_the_difference(
    tmp_path: Path, other: Any, match: str
) -> None:
    path = _horde().save(tmp_path / "h.npz")
    target = other()
    before = target.learner.theta.copy()
    with pytest.raises(ValueError, match=match) as info:
        target.restore(path)
    assert str(path) in str(info.value)
    np.testing.assert_array_equal(target.learner.theta, before)  # nothing half-restored


def test_a_learner_file_is_not_a_horde_file(tmp_path: Path) -> None:
    horde = _horde()
    path = horde.learner.save(tmp_path / "l.npz")
    with pytest.raises(ValueError, match="a checkpoint of a 'GQLambda', not of a 'Horde'"):
        horde.restore(path)
    with pytest.raises(ValueError, match="not of a 'GQLambda'"):
        GQLambda.load(horde.save(tmp_path / "h.npz"))


class _Payload:
    """Unpickling this would create a file: the proof that code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (Path.touch, (self.marker,))


def test_a_file_holding_a_pickled_object_is_refused_without_running_it(tmp_path: Path) -> None:
    marker = tmp_path / "code-ran"
    payload = np.array([_Payload(marker)], dtype=object)
    good = _learner(0.9).save(tmp_path / "good.npz")
    with np.load(good, allow_pickle=False) as z:
        members = {name: z[name] for name in z.files}
    # a checkpoint whose θ was replaced by an object array (np.savez pickles it)
    evil = tmp_path / "evil.npz"
    with open(evil, "wb") as f:
        np.savez(f, **(members | {"learner/theta": payload}))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"evil\.npz.*pickled object"):
        GQLambda.load(evil)
    # a bare pickle, and a bare .npy of objects
    bare = tmp_path / "bare.npz"
    bare.write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(ValueError, match=r"bare\.npz.*pickled"):
        GQLambda.load(bare)
    npy = tmp_path / "objects.npy"
    np.save(npy, payload, allow_pickle=True)
    with pytest.raises(ValueError, match=r"objects\.npy.*pickled"):
        GQLambda.load(npy)
    assert not marker.exists()


def _rewrite(
    path: Path,
    out: Path,
    header_change: dict[str, Any] | None = None,
    arrays_change: dict[str, np.ndarray] | None = None,
    drop: Callable[[str], bool] = lambda name: False,
) -> Path:
    """A copy of a checkpoint with its header or arrays changed (members ``drop`` names
    left out) and its checksum made valid."""
    with np.load(path, allow_pickle=False) as z:
        members = {name: z[name] for name in z.files if not drop(name)}
    header = json.loads(str(members.pop("header"))) | (header_change or {})
    members.pop("sha256")
    members |= arrays_change or {}
    text = json.dumps(header, sort_keys=True)
    with open(out, "wb") as f:
        np.savez(
            f,
            header=np.array(text),
            sha256=np.array(checkpoint.checksum(text, members)),
            **members,  # type: ignore[arg-type]
        )
    return out


def test_bad_files_are_a_value_error_naming_the_file(tmp_path: Path) -> None:
    learner = _learner(0.9)
    for args in _learner_stream(2, 10, False):
        learner.update(*args)
    good = learner.save(tmp_path / "good.npz")
    data = good.read_bytes()
    cases: dict[str, tuple[bytes | Path, str]] = {}
    for cut in (0, 10, len(data) // 3, len(data) - 30):
        cases[f"truncated{cut}.npz"] = (data[:cut], "not a readable|truncated|corrupt|not a horde")
    # one flipped bit in θ's bytes: the zip's CRC or our checksum sees it
    theta_at = data.find(learner.theta.tobytes()[:16])
    assert theta_at > 0
    flipped = bytearray(data)
    flipped[theta_at + 3] ^= 0x10
    cases["bitflip.npz"] = (bytes(flipped), "corrupt")
    cases["text.npz"] = (b"hello, world\n", "not a horde checkpoint|pickled")
    cases["version.npz"] = (
        _rewrite(good, tmp_path / "version.npz", {"version": 4}),
        "checkpoint format version 4; this horde reads versions 1, 2 and 3",
    )
    cases["format.npz"] = (_rewrite(good, tmp_path / "format.npz", {"format": "x"}), "format 'x'")
    cases["size.npz"] = (
        _rewrite(good, tmp_path / "size.npz", None, {"learner/theta": np.zeros((3, 5))}),
        r"learner/theta has the wrong size or type: the file has float64 of shape \(3, 5\)",
    )
    cases["dtype.npz"] = (
        _rewrite(
            good, tmp_path / "dtype.npz", None, {"learner/w": np.zeros((3, N_FEATURES), np.float32)}
        ),
        "learner/w has the wrong size or type",
    )
    cases["nan.npz"] = (
        _rewrite(good, tmp_path / "nan.npz", None, {"learner/e": np.full((3, N_FEATURES), np.nan)}),
        "learner/e holds NaN",
    )
    cases["steps.npz"] = (
        _rewrite(
            good, tmp_path / "steps.npz", {"learner_state": {"steps": -1, "e_support_known": False}}
        ),
        "steps must be a non-negative int",
    )
    cases["settings.npz"] = (
        _rewrite(good, tmp_path / "settings.npz", {"learner": {"n_demons": 3}}),
        "lacks the learner setting",
    )
    no_checksum = tmp_path / "nosum.npz"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(no_checksum, "w") as dst:
        for item in src.infolist():
            if item.filename != "sha256.npy":
                dst.writestr(item, src.read(item))
    cases["nosum.npz"] = (no_checksum, "no 'sha256' text member")
    for name, (content, match) in cases.items():
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        with pytest.raises(ValueError, match=match) as info:
            GQLambda.load(path)
        assert str(path) in str(info.value), name
    with pytest.raises(ValueError, match="must be a file"):
        GQLambda.load(tmp_path)
    with pytest.raises(FileNotFoundError, match=r"missing\.npz"):
        GQLambda.load(tmp_path / "missing.npz")


def test_a_checksum_mismatch_is_refused(tmp_path: Path) -> None:
    good = _learner(0.9).save(tmp_path / "good.npz")
    with np.load(good, allow_pickle=False) as z:
        members = {name: z[name] for name in z.files}
    members["learner/theta"] = members["learner/theta"] + 1.0  # valid zip, stale checksum
    bad = tmp_path / "stale.npz"
    with open(bad, "wb") as f:
        np.savez(f, **members)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"stale\.npz: corrupt checkpoint \(its SHA-256"):
        GQLambda.load(bad)


def test_a_failed_save_leaves_the_previous_checkpoint_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    learner = _learner(0.9)
    path = learner.save(tmp_path / "c.npz")
    before = path.read_bytes()
    for args in _learner_stream(3, 5, False):
        learner.update(*args)

    def broken_savez(file: Any, **arrays: Any) -> None:
        file.write(b"PK\x03\x04 half a zip")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken_savez)
    with pytest.raises(OSError, match="disk full"):
        learner.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["c.npz"]  # no temporary file left


def test_a_non_finite_learner_is_not_saved(tmp_path: Path) -> None:
    learner = _learner(0.9)
    learner.theta[1, 2] = np.inf
    with pytest.raises(ValueError, match="cannot checkpoint learner/theta: it holds NaN"):
        learner.save(tmp_path / "c.npz")
    assert not (tmp_path / "c.npz").exists()


def test_the_checkpoint_has_the_documented_members(tmp_path: Path) -> None:
    path = _horde().save(tmp_path / "h.ckpt")  # any suffix: numpy must not append .npz
    assert path.exists() and not (tmp_path / "h.ckpt.npz").exists()
    header, arrays = checkpoint.read_checkpoint(path)
    assert sorted(arrays) == sorted([*checkpoint._LEARNER_ARRAYS, "learner/e"])
    assert header["format"] == "horde checkpoint" and header["version"] == 3
    assert header["kind"] == "Horde" and header["learner_class"] == "GQLambda"
    assert sorted(header["learner"]) == sorted(GQLambda(1, 1, 0.1, 0.0, 0.0).settings())
    assert header["horde"]["question_names"] == [q.name for q in _questions()]
    assert header["horde"]["policies"][0] == {
        "class": "DeterministicPolicy",
        "probabilities": [1.0, 0.0],
    }
    names = (*checkpoint._LEARNER_ARRAYS, *checkpoint._TRACE_ARRAYS, *checkpoint._LAZY_ARRAYS)
    for name in names:
        assert f"``{name}``" in checkpoint.__doc__  # type: ignore[operator]
    for key in ("steps", "e_support_known", "lazy_live", "lazy_since_sync"):
        assert f"``{key}``" in checkpoint.__doc__  # type: ignore[operator]


def test_only_a_known_learner_class_is_checkpointed(tmp_path: Path) -> None:
    class Other(GQLambda):
        pass

    other = Other(2, 3, alpha=0.1, eta=0.0, lam=0.0)
    with pytest.raises(
        TypeError,
        match=r"checkpoints hold a learner of the classes \['AutostepGQLambda', 'GQLambda', "
        r"'TrueOnlineGQLambda'\]; got tests\.test_checkpoint\..*Other",
    ):
        other.save(tmp_path / "o.npz")
    assert not (tmp_path / "o.npz").exists()


def test_dtype_on_divergence_and_reset_counts_survive_a_checkpoint(tmp_path: Path) -> None:
    learner = GQLambda(3, 4, alpha=0.1, eta=0.0, lam=0.5, dtype=np.float32, on_divergence="reset")
    phi = np.eye(4)[[0, 1, 2]]
    learner.update(phi, np.ones(3), np.ones(3), np.zeros(3), np.full(3, 0.9), phi)
    learner._n_resets[1] = 2  # as if demon 1 had diverged twice
    path = learner.save(tmp_path / "learner.npz")
    loaded = GQLambda.load(path)
    assert loaded.dtype == np.float32 and loaded.on_divergence == "reset"
    assert loaded.theta.tobytes() == learner.theta.tobytes()
    assert loaded.n_resets.tolist() == [0, 2, 0]
    other = GQLambda(3, 4, alpha=0.1, eta=0.0, lam=0.5, dtype=np.float32)  # raise, not reset
    with pytest.raises(ValueError, match="on_divergence"):
        checkpoint.restore_learner(other, path)


# --- trace groups and lazy learners (format version 2) ------------------------------------------
GROUPS = ["slow", "slow", "fast", "fast", "fast"]  # demons that share a trace
GROUP_LAM = {"slow": 0.9, "fast": 0.5}


def _grouped_learner(lazy: bool = False, **kw: Any) -> GQLambda:
    settings: dict[str, Any] = dict(
        alpha=[0.05, 0.1, 0.02, 0.03, 0.08],
        eta=0.0 if lazy else 0.4,
        lam=[GROUP_LAM[g] for g in GROUPS],
        trace_groups=GROUPS,
        lazy=lazy,
    )
    return GQLambda(5, N_FEATURES, **(settings | kw))


def _grouped_stream(seed: int, n: int, kind: str) -> list[tuple[Any, ...]]:
    """Shared φ_t, and ρ, γ equal within each trace group (the groups' promise). ``binary``:
    sparse binary φ_t and φ̄_{t+1} (the lazy step's case), γ and ρ sometimes 0 (the trace
    restarts); ``slow``: binary, γ λ ρ near 1 (the lazy weights synchronise on the interval
    only); ``dense``: dense φ_t, sparse φ̄_{t+1} with values."""
    rng = np.random.default_rng(seed)
    groups = np.asarray(GROUPS)
    out = []
    for _ in range(n):
        per_group = {g: rng.random(2) for g in GROUP_LAM}
        if kind == "slow":
            rho = np.ones(5)
            gamma = np.full(5, 0.999)
        else:
            rho = np.array([per_group[g][0] * 2 for g in groups])
            gamma = np.array([per_group[g][1] for g in groups])
            if kind == "binary" and rng.random() < 0.05:
                gamma[groups == "fast"] = 0.0
        phi_idx = rng.choice(N_FEATURES, 3, replace=False)
        bar_idx = rng.choice(N_FEATURES, 2, replace=False)
        if kind == "dense":
            phi: Any = rng.normal(size=N_FEATURES)
            phi_bar: Any = SparseFeatures(bar_idx, rng.random(2), N_FEATURES)
        else:
            phi = SparseFeatures(phi_idx, None, N_FEATURES)
            phi_bar = SparseFeatures(bar_idx, None, N_FEATURES)
        out.append((phi, rho, rng.normal(size=5), rng.normal(size=5), gamma, phi_bar))
    return out


def _assert_same_learner(a: GQLambda, b: GQLambda) -> None:
    """Every array an update reads or reports, bit for bit (reading θ synchronises a lazy
    learner; call this only at the end)."""
    for name in ("theta", "w", "e", "traces", "n_resets"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    for ord in (1, 2, np.inf):
        assert a.last_theta_change_norm(ord).tobytes() == b.last_theta_change_norm(ord).tobytes()
    assert a.steps == b.steps


@pytest.mark.parametrize(
    ("lazy", "kind", "n", "k", "backend"),
    [
        (False, "dense", 120, 70, "numba"),
        (False, "binary", 120, 70, "numba"),
        (False, "dense", 60, 25, "numpy"),
        (True, "binary", 200, 113, "numba"),
        (True, "slow", 700, 300, "numba"),
    ],
)
def test_grouped_and_lazy_learners_resume_bit_for_bit(
    tmp_path: Path, lazy: bool, kind: str, n: int, k: int, backend: str
) -> None:
    stream = _grouped_stream(4, n, kind)
    # "slow": γ λ ρ = 0.999 or 1, so C stays in range and the lazy weights synchronise every
    # LAZY_SYNC_INTERVAL = 256 steps only: at 256 and 512, and k = 300 is 44 steps after one
    settings: dict[str, Any] = dict(backend=backend)
    if kind == "slow":
        settings["lam"] = [1.0, 1.0, 0.999, 0.999, 0.999]
        settings["alpha"] = [1e-6, 2e-6, 1e-6, 3e-6, 2e-6]  # the traces grow to ~10²
    straight = _grouped_learner(lazy, **settings)
    deltas = [straight.update(*args) for args in stream]

    first = _grouped_learner(lazy, **settings)
    for args in stream[:k]:
        first.update(*args)
    if lazy:  # the lazy state is live at step k, so the file must carry it as it is
        assert first._lazy_live and first._lazy is not None
        assert first._lazy.since_sync == (44 if kind == "slow" else first._lazy.since_sync) > 0
    path = first.save(tmp_path / "grouped.npz")
    header, arrays = checkpoint.read_checkpoint(path)
    assert header["learner_state"]["lazy_live"] is lazy
    assert "learner/traces" in arrays and "learner/e" not in arrays
    assert arrays["learner/traces"].shape == (2, N_FEATURES)

    resumed = GQLambda.load(path)
    if lazy:  # the lazy state as it was, to the bit
        assert resumed._lazy is not None and first._lazy is not None
        assert resumed._lazy_live and resumed._lazy.since_sync == first._lazy.since_sync
        for a, b in zip(
            checkpoint._lazy_fields(resumed._lazy),
            checkpoint._lazy_fields(first._lazy),
            strict=True,
        ):
            assert a.tobytes() == b.tobytes()
    assert resumed.lazy is lazy and resumed.trace_groups is not None
    assert resumed.trace_groups.tolist() == GROUPS
    resumed_deltas = [resumed.update(*args) for args in stream[k:]]
    saver_deltas = [first.update(*args) for args in stream[k:]]  # saving changed nothing
    assert np.array(resumed_deltas).tobytes() == np.array(deltas[k:]).tobytes()
    assert np.array(saver_deltas).tobytes() == np.array(deltas[k:]).tobytes()
    _assert_same_learner(resumed, straight)
    _assert_same_learner(first, straight)


def test_a_lazy_checkpoint_holds_the_up_to_date_weights(tmp_path: Path) -> None:
    """The file's θ and traces are the learner's, synchronised on a copy: what reading
    ``theta`` then gives, to the bit."""
    learner = _grouped_learner(lazy=True)
    for args in _grouped_stream(5, 40, "binary"):
        learner.update(*args)
    assert learner._lazy_live
    _, arrays = checkpoint.read_checkpoint(learner.save(tmp_path / "lazy.npz"))
    assert learner._lazy_live  # saving did not synchronise
    assert arrays["learner/theta"].tobytes() == learner.theta.tobytes()
    assert arrays["learner/traces"].tobytes() == learner.traces.tobytes()


@pytest.mark.parametrize(
    ("other", "match"),
    [
        (
            lambda: _grouped_learner(trace_groups=["slow", "slow", "fast", "fast", "other"]),
            r"learner setting 'trace_groups' differs: the checkpoint has 'fast' at index 4,"
            r" this one has 'other'",
        ),
        (
            lambda: _grouped_learner(trace_groups=None),
            r"learner setting 'trace_groups' differs: the checkpoint has \['slow'.*, this one"
            r" has None",
        ),
        (lambda: _grouped_learner(lazy=True, eta=0.0), "learner setting 'eta' differs"),
    ],
)
def test_restoring_into_other_trace_groups_names_the_file_and_the_difference(
    tmp_path: Path, other: Any, match: str
) -> None:
    source = _grouped_learner()
    for args in _grouped_stream(7, 10, "dense"):
        source.update(*args)
    path = source.save(tmp_path / "g.npz")
    target = other()
    with pytest.raises(ValueError, match=match) as info:
        checkpoint.restore_learner(target, path)
    assert str(path) in str(info.value)


def test_a_lazy_file_does_not_load_into_an_eager_learner(tmp_path: Path) -> None:
    lazy = _grouped_learner(lazy=True)
    for args in _grouped_stream(8, 30, "binary"):
        lazy.update(*args)
    path = lazy.save(tmp_path / "lazy.npz")
    with pytest.raises(ValueError, match=r"lazy\.npz.*learner setting 'lazy' differs"):
        checkpoint.restore_learner(_grouped_learner(lazy=False, eta=0.0), path)
    # a lazy file whose lazy members were dropped (and its checksum remade) is refused
    cut = _rewrite(path, tmp_path / "cut.npz", drop=lambda name: name.startswith("lazy/"))
    with pytest.raises(ValueError, match=r"cut\.npz: checkpoint members differ.*missing \['lazy/"):
        GQLambda.load(cut)


def test_a_grouped_file_without_its_traces_is_refused(tmp_path: Path) -> None:
    path = _grouped_learner().save(tmp_path / "g.npz")
    bad = _rewrite(path, tmp_path / "no_traces.npz", drop=lambda name: name == "learner/traces")
    with pytest.raises(
        ValueError, match=r"no_traces\.npz.*missing \['learner/e or learner/traces'\]"
    ):
        GQLambda.load(bad)


V1_FILE = Path(__file__).parent / "checkpoint_files" / "gq_lambda_v1.npz"


def _v1_stream(n: int) -> list[tuple[Any, ...]]:
    """The stream the version 1 file was written after 20 steps of (see its header)."""
    rng = np.random.default_rng(20261216)
    return [
        (
            rng.normal(size=6),
            rng.random(3) * 2,
            rng.normal(size=3),
            rng.normal(size=3),
            rng.random(3),
            rng.normal(size=(3, 6)) * 0.3,
        )
        for _ in range(n)
    ]


def test_a_version_1_file_still_loads_and_resumes_bit_for_bit() -> None:
    """gq_lambda_v1.npz was written by the version 1 code (commit 7940dc7): GQLambda(3, 6,
    alpha=[0.05, 0.1, 0.02], eta=0.5, lam=0.8) after 20 steps of ``_v1_stream``."""
    header, arrays = checkpoint.read_checkpoint(V1_FILE)
    assert header["version"] == 1 and "learner/traces" not in arrays
    assert header["learner"]["lazy"] is False and header["learner_state"]["lazy_live"] is False
    loaded = GQLambda.load(V1_FILE)
    assert loaded.steps == 20 and loaded.trace_groups is None and not loaded.lazy
    straight = GQLambda(3, 6, alpha=[0.05, 0.1, 0.02], eta=0.5, lam=0.8)
    _assert_resumes_as_saved_after_20_steps(loaded, straight, _v1_stream(30), ("theta", "w", "e"))


def _assert_resumes_as_saved_after_20_steps(
    loaded: GQLambda, straight: GQLambda, stream: list[tuple[Any, ...]], names: tuple[str, ...]
) -> None:
    """``loaded`` (saved after ``stream[:20]``) equals ``straight`` run through them, and both
    continue alike, bit for bit."""
    for args in stream[:20]:
        straight.update(*args)
    for name in names:
        assert getattr(loaded, name).tobytes() == getattr(straight, name).tobytes(), name
    for args in stream[20:]:
        assert loaded.update(*args).tobytes() == straight.update(*args).tobytes()
    assert loaded.theta.tobytes() == straight.theta.tobytes()


def test_a_version_1_file_cannot_claim_version_2_members(tmp_path: Path) -> None:
    bad = _rewrite(V1_FILE, tmp_path / "v1_traces.npz", None, {"learner/traces": np.zeros((1, 6))})
    with pytest.raises(ValueError, match=r"v1_traces\.npz.*unexpected \['learner/traces'\]"):
        GQLambda.load(bad)


V2_FILE = Path(__file__).parent / "checkpoint_files" / "gq_lambda_v2_groups.npz"


def _v2_stream(n: int) -> list[tuple[Any, ...]]:
    """The stream the version 2 file was written after 20 steps of (ρ and γ shared, so that
    the trace groups' promise holds)."""
    rng = np.random.default_rng(20261217)
    out = []
    for _ in range(n):
        phi, rho, r = rng.normal(size=6), rng.random(4) * 2, rng.normal(size=4)
        z, gamma, phi_bar = rng.normal(size=4), rng.random(4), rng.normal(size=6) * 0.3
        out.append((phi, float(rho[0]), r, z, float(gamma[0]), phi_bar))
    return out


def test_a_version_2_file_still_loads_and_resumes_bit_for_bit() -> None:
    """gq_lambda_v2_groups.npz was written by the version 2 code (commit 75096db):
    GQLambda(4, 6, alpha=[0.05, 0.1, 0.02, 0.03], eta=0.5, lam=0.8, trace_groups=[0, 0, 1, 1])
    after 20 steps of ``_v2_stream``."""
    header, arrays = checkpoint.read_checkpoint(V2_FILE)
    assert header["version"] == 2 and header["learner_class"] == "GQLambda"
    assert "learner/traces" in arrays
    loaded = GQLambda.load(V2_FILE)
    assert loaded.steps == 20 and loaded.trace_groups is not None
    straight = GQLambda(4, 6, [0.05, 0.1, 0.02, 0.03], 0.5, 0.8, trace_groups=[0, 0, 1, 1])
    _assert_resumes_as_saved_after_20_steps(
        loaded, straight, _v2_stream(30), ("theta", "w", "traces")
    )
