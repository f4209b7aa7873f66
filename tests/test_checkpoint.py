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
    path = checkpoint.save(first, tmp_path / "learner.npz")
    resumed = checkpoint.load(path)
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
    loaded = checkpoint.load(checkpoint.save(learner, tmp_path / "c.npz"))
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
    path = checkpoint.save(first, tmp_path / "horde.npz")
    del first
    resumed = make()  # a fresh process would build it the same way
    checkpoint.restore(resumed, path)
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
        (
            lambda: _horde(_questions()[:3]),
            r"constant_cumulant: \[1.0, None, None, 0.5\] in the file, \[1.0, None, None\] here",
        ),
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
            r"question_names\[3\]: 'mixed' in the file, 'renamed' here",
        ),
        (lambda: _horde(_questions(gamma=0.95)), r"constant_gamma\[1\]: "),
        (
            lambda: Horde(OneHotStateAction((5,), 2), _questions(), alpha=0.1, eta=0.3, lam=0.8),
            r"features_sizes\[0\]: ",
        ),
        (lambda: _horde(alpha=0.2), r"learner.alpha\[0\]: 0.1 in the file, 0.2 here"),
        (lambda: _horde(lam=0.0), r"learner.lam\[0\]: "),
        (lambda: _horde(norm=1), "norm: 2.0 in the file, 1.0 here"),
        (lambda: _horde(backend="numpy"), "learner.backend: 'numba' in the file, 'numpy' here"),
    ],
)
def test_restoring_into_a_different_horde_names_the_file_and_the_difference(
    tmp_path: Path, other: Any, match: str
) -> None:
    path = checkpoint.save(_horde(), tmp_path / "h.npz")
    target = other()
    before = target.learner.theta.copy()
    with pytest.raises(ValueError, match=match) as info:
        checkpoint.restore(target, path)
    assert str(path) in str(info.value)
    np.testing.assert_array_equal(target.learner.theta, before)  # nothing half-restored


def test_a_learner_file_is_not_a_horde_file(tmp_path: Path) -> None:
    horde = _horde()
    path = checkpoint.save(horde.learner, tmp_path / "l.npz")
    with pytest.raises(ValueError, match="a checkpoint of a 'GQLambda', not of 'Horde'"):
        checkpoint.restore(horde, path)
    with pytest.raises(ValueError, match="a checkpoint of a 'Horde', not of a learner"):
        checkpoint.load(checkpoint.save(horde, tmp_path / "h.npz"))


class _Payload:
    """Unpickling this would create a file: the proof that code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (Path.touch, (self.marker,))


def test_a_file_holding_a_pickled_object_is_refused_without_running_it(tmp_path: Path) -> None:
    marker = tmp_path / "code-ran"
    payload = np.array([_Payload(marker)], dtype=object)
    good = checkpoint.save(_learner(0.9), tmp_path / "good.npz")
    with np.load(good, allow_pickle=False) as z:
        members = {name: z[name] for name in z.files}
    # a checkpoint whose θ was replaced by an object array (np.savez pickles it)
    evil = tmp_path / "evil.npz"
    with open(evil, "wb") as f:
        np.savez(f, **(members | {"state/theta": payload}))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"evil\.npz.*pickled object"):
        checkpoint.load(evil)
    # a bare pickle, and a bare .npy of objects
    bare = tmp_path / "bare.npz"
    bare.write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(ValueError, match=r"bare\.npz.*pickled"):
        checkpoint.load(bare)
    npy = tmp_path / "objects.npy"
    np.save(npy, payload, allow_pickle=True)
    with pytest.raises(ValueError, match=r"objects\.npy.*pickled"):
        checkpoint.load(npy)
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
    good = checkpoint.save(learner, tmp_path / "good.npz")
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
        _rewrite(good, tmp_path / "version.npz", {"version": 3}),
        "checkpoint format version 3; this horde reads version 4",
    )
    cases["format.npz"] = (_rewrite(good, tmp_path / "format.npz", {"format": "x"}), "format 'x'")
    cases["size.npz"] = (
        _rewrite(good, tmp_path / "size.npz", None, {"state/theta": np.zeros((3, 5))}),
        r"state\['theta'\] must have shape \(3, 12\) and dtype float64; got float64 of shape"
        r" \(3, 5\)",
    )
    cases["dtype.npz"] = (
        _rewrite(
            good, tmp_path / "dtype.npz", None, {"state/w": np.zeros((3, N_FEATURES), np.float32)}
        ),
        r"state\['w'\] must have shape \(3, 12\) and dtype float64; got float32",
    )
    cases["nan.npz"] = (
        _rewrite(good, tmp_path / "nan.npz", None, {"state/e": np.full((3, N_FEATURES), np.nan)}),
        "e must be finite",
    )
    header = json.loads(str(np.load(good)["header"]))
    steps = {"parts": {"state": header["parts"]["state"] | {"steps": -1}}}
    cases["steps.npz"] = (
        _rewrite(good, tmp_path / "steps.npz", steps),
        "part 'state' does not fit: steps must be an int >= 0; got -1",
    )
    cases["settings.npz"] = (
        _rewrite(good, tmp_path / "settings.npz", {"settings": {"n_demons": 3}}),
        "the checkpoint's learner settings are invalid",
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
            checkpoint.load(path)
        assert str(path) in str(info.value), name
    with pytest.raises(ValueError, match="must be a file"):
        checkpoint.load(tmp_path)
    with pytest.raises(FileNotFoundError, match=r"missing\.npz"):
        checkpoint.load(tmp_path / "missing.npz")


def test_a_checksum_mismatch_is_refused(tmp_path: Path) -> None:
    good = checkpoint.save(_learner(0.9), tmp_path / "good.npz")
    with np.load(good, allow_pickle=False) as z:
        members = {name: z[name] for name in z.files}
    members["state/theta"] = members["state/theta"] + 1.0  # valid zip, stale checksum
    bad = tmp_path / "stale.npz"
    with open(bad, "wb") as f:
        np.savez(f, **members)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"stale\.npz: corrupt checkpoint \(its SHA-256"):
        checkpoint.load(bad)


def test_a_failed_save_leaves_the_previous_checkpoint_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    learner = _learner(0.9)
    path = checkpoint.save(learner, tmp_path / "c.npz")
    before = path.read_bytes()
    for args in _learner_stream(3, 5, False):
        learner.update(*args)

    def broken_savez(file: Any, **arrays: Any) -> None:
        file.write(b"PK\x03\x04 half a zip")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken_savez)
    with pytest.raises(OSError, match="disk full"):
        checkpoint.save(learner, path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["c.npz"]  # no temporary file left


def test_a_non_finite_learner_is_not_saved(tmp_path: Path) -> None:
    learner = _learner(0.9)
    learner.theta[1, 2] = np.inf
    with pytest.raises(ValueError, match="cannot checkpoint state/theta: it holds NaN"):
        checkpoint.save(learner, tmp_path / "c.npz")
    assert not (tmp_path / "c.npz").exists()


def test_the_checkpoint_has_the_documented_members(tmp_path: Path) -> None:
    path = checkpoint.save(_horde(), tmp_path / "h.ckpt")  # any suffix: numpy must not append .npz
    assert path.exists() and not (tmp_path / "h.ckpt.npz").exists()
    header, arrays = checkpoint._read(Path(path))
    state = ("theta", "w", "e", "gamma_t", "norms", "n_resets", "e_support")
    assert sorted(arrays) == sorted(f"state/{key}" for key in state)
    assert header["format"] == "horde checkpoint" and header["version"] == 4
    assert header["kind"] == "Horde" and header["settings"]["learner_class"] == "GQLambda"
    assert sorted(header["parts"]["state"]) == ["steps"]
    assert sorted(header["settings"]["learner"]) == sorted(GQLambda(1, 1, 0.1, 0.0, 0.0).settings())
    assert header["settings"]["question_names"] == [q.name for q in _questions()]
    assert header["settings"]["policies"][0] == {
        "class": "DeterministicPolicy",
        "probabilities": [1.0, 0.0],
    }
    for key in ("format", "version", "kind", "settings", "parts", "arrays", "provenance"):
        assert f"``{key}``" in checkpoint.__doc__  # type: ignore[operator]


def test_only_a_known_learner_class_is_checkpointed(tmp_path: Path) -> None:
    class Other(GQLambda):
        pass

    other = Other(2, 3, alpha=0.1, eta=0.0, lam=0.0)
    with pytest.raises(
        TypeError,
        match=r"checkpoints hold a Horde or a learner of the classes \['AutostepGQLambda', "
        r"'GQLambda', 'RetraceGQ', 'TreeBackupGQ', 'TrueOnlineGQLambda'\]; got "
        r"tests\.test_checkpoint\..*Other",
    ):
        checkpoint.save(other, tmp_path / "o.npz")
    assert not (tmp_path / "o.npz").exists()


def test_dtype_on_divergence_and_reset_counts_survive_a_checkpoint(tmp_path: Path) -> None:
    learner = GQLambda(3, 4, alpha=0.1, eta=0.0, lam=0.5, dtype=np.float32, on_divergence="reset")
    phi = np.eye(4)[[0, 1, 2]]
    learner.update(phi, np.ones(3), np.ones(3), np.zeros(3), np.full(3, 0.9), phi)
    learner._n_resets[1] = 2  # as if demon 1 had diverged twice
    path = checkpoint.save(learner, tmp_path / "learner.npz")
    loaded = checkpoint.load(path)
    assert loaded.dtype == np.float32 and loaded.on_divergence == "reset"
    assert loaded.theta.tobytes() == learner.theta.tobytes()
    assert loaded.n_resets.tolist() == [0, 2, 0]
    other = GQLambda(3, 4, alpha=0.1, eta=0.0, lam=0.5, dtype=np.float32)  # raise, not reset
    with pytest.raises(ValueError, match="on_divergence: 'reset' in the file, 'raise' here"):
        checkpoint.restore(other, path)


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
    path = checkpoint.save(first, tmp_path / "grouped.npz")
    header, arrays = checkpoint._read(Path(path))
    assert header["parts"]["state"].get("lazy_live", False) is lazy
    assert "state/traces" in arrays and "state/e" not in arrays
    assert arrays["state/traces"].shape == (2, N_FEATURES)

    resumed = checkpoint.load(path)
    if lazy:  # the lazy state as it was, to the bit
        assert resumed._lazy is not None and first._lazy is not None
        assert resumed._lazy_live and resumed._lazy.since_sync == first._lazy.since_sync
        for key, value in first._lazy.get_state().items():
            assert (
                np.asarray(value).tobytes() == np.asarray(resumed._lazy.get_state()[key]).tobytes()
            )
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
    _, arrays = checkpoint._read(Path(checkpoint.save(learner, tmp_path / "lazy.npz")))
    assert learner._lazy_live  # saving did not synchronise
    assert arrays["state/theta"].tobytes() == learner.theta.tobytes()
    assert arrays["state/traces"].tobytes() == learner.traces.tobytes()


@pytest.mark.parametrize(
    ("other", "match"),
    [
        (
            lambda: _grouped_learner(trace_groups=["slow", "slow", "fast", "fast", "other"]),
            r"trace_groups\[4\]: 'fast' in the file, 'other' here",
        ),
        (
            lambda: _grouped_learner(trace_groups=None),
            r"trace_groups: \['slow'.*\] in the file, None here",
        ),
        (lambda: _grouped_learner(lazy=True, eta=0.0), r"eta\[0\]: 0.4 in the file, 0.0 here"),
    ],
)
def test_restoring_into_other_trace_groups_names_the_file_and_the_difference(
    tmp_path: Path, other: Any, match: str
) -> None:
    source = _grouped_learner()
    for args in _grouped_stream(7, 10, "dense"):
        source.update(*args)
    path = checkpoint.save(source, tmp_path / "g.npz")
    target = other()
    with pytest.raises(ValueError, match=match) as info:
        checkpoint.restore(target, path)
    assert str(path) in str(info.value)


def test_a_lazy_file_does_not_load_into_an_eager_learner(tmp_path: Path) -> None:
    lazy = _grouped_learner(lazy=True)
    for args in _grouped_stream(8, 30, "binary"):
        lazy.update(*args)
    path = checkpoint.save(lazy, tmp_path / "lazy.npz")
    with pytest.raises(ValueError, match=r"lazy\.npz.*lazy: True in the file, False here"):
        checkpoint.restore(_grouped_learner(lazy=False, eta=0.0), path)
    # a lazy file whose lazy members were dropped (and its checksum remade) is refused
    cut = _rewrite(path, tmp_path / "cut.npz", drop=lambda name: name.startswith("state/lazy/"))
    with pytest.raises(
        ValueError, match=r"cut\.npz: the checkpoint's arrays differ from those its header lists"
    ):
        checkpoint.load(cut)


def test_a_grouped_file_without_its_traces_is_refused(tmp_path: Path) -> None:
    path = checkpoint.save(_grouped_learner(), tmp_path / "g.npz")
    bad = _rewrite(path, tmp_path / "no_traces.npz", drop=lambda name: name == "state/traces")
    with pytest.raises(ValueError, match=r"no_traces\.npz: the checkpoint's arrays differ"):
        checkpoint.load(bad)


@pytest.mark.parametrize(("saved", "here"), [(1, 1.0), (1, True), (1.0, True), (0, False)])
def test_settings_equal_in_python_but_of_another_type_differ(
    tmp_path: Path, saved: Any, here: Any
) -> None:
    """1 == 1.0 == True in Python, but a run of ``every=1`` is not one of ``every=True``: the
    comparison of settings looks at the type as well as the value."""
    path = checkpoint.save_state(tmp_path / "run.npz", "run", {"every": saved}, {})
    assert checkpoint.load_state(path, "run", {"every": saved}) == {}
    with pytest.raises(ValueError, match=rf"run\.npz: .*every: {saved!r} in the file, {here!r}"):
        checkpoint.load_state(path, "run", {"every": here})
    # and a learner's: a setting that reads back as another type is refused by name
    learner = _learner(0.9)
    good = checkpoint.save(learner, tmp_path / "l.npz")
    header = json.loads(str(np.load(good)["header"]))
    other = _rewrite(
        good, tmp_path / "typed.npz", {"settings": header["settings"] | {"n_demons": 3.0}}
    )
    with pytest.raises(ValueError, match=r"typed\.npz: .*n_demons: 3.0 in the file, 3 here"):
        checkpoint.restore(learner, other)
