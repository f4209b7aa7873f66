"""GTB(λ) (TreeBackupGQ) and gradient Retrace(λ) (RetraceGQ): numba = numpy, a hand-computed
table, the limiting cases (η = 0: GQ(λ) with κ/λ for ρ, bit for bit; λ = 0: GQ(0)), the state
as data and checkpoints, the transactional divergence check, the argument errors, Horde
passing π(a_t|s_t), and the same bits on another CPU."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from horde import checkpoint
from horde.features import OneHotStateAction
from horde.horde import Horde
from horde.learners import GQLambda, RetraceGQ, TreeBackupGQ
from horde.learners.bounded import _BoundedTraceGQ
from horde.questions import ConstantPolicy, DeterministicPolicy, discounted_return_question
from tests.test_cpu_independence import FOREIGN_CPU, ROOT
from tests.test_learners_common import KINDS, features

LEARNERS = [TreeBackupGQ, RetraceGQ]
BACKENDS = ["numba", "numpy"]


def _stream(seed: int, n_steps: int, d: int, n: int, phi_kind: str, pbar_kind: str) -> list:
    """Update arguments (φ, ρ, r, z, γ, φ̄, π) with ρ up to 4 (Retrace truncates) and π ∈ [0, 1]."""
    rng = np.random.default_rng(seed)
    return [
        (
            features(rng, phi_kind, d, n, 3, "random"),
            rng.random(d) * 4.0,
            rng.normal(size=d),
            rng.normal(size=d),
            rng.random(d),
            features(rng, pbar_kind, d, n, 4, "random"),
            rng.random(d),
        )
        for _ in range(n_steps)
    ]


def _run(learner: _BoundedTraceGQ, stream: list) -> list[np.ndarray]:
    return [learner.update(*args[:6], pi=args[6]) for args in stream]


@pytest.mark.parametrize("cls", LEARNERS)
@pytest.mark.parametrize("phi_kind", KINDS)
@pytest.mark.parametrize("pbar_kind", ["dense2", "sparse1"])
@pytest.mark.parametrize("eta", [0.0, 0.7])
def test_numba_matches_numpy(cls: type, phi_kind: str, pbar_kind: str, eta: float) -> None:
    d, n = 4, 9
    stream = _stream(3, 40, d, n, phi_kind, pbar_kind)
    fused, ref = (cls(d, n, 0.05, eta, [0.0, 0.5, 0.9, 1.0], backend=b) for b in BACKENDS)
    for args in stream:
        np.testing.assert_allclose(
            fused.update(*args[:6], pi=args[6]), ref.update(*args[:6], pi=args[6]),
            rtol=1e-11, atol=1e-12,
        )  # fmt: skip
        for name in ("theta", "w", "e", "pending"):
            np.testing.assert_allclose(
                getattr(fused, name), getattr(ref, name), rtol=1e-11, atol=1e-12, err_msg=name
            )
        np.testing.assert_allclose(
            fused.last_theta_change_norm(1), ref.last_theta_change_norm(1), rtol=1e-11, atol=1e-12
        )
    assert np.abs(fused.theta).max() > 0.01
    assert bool(np.abs(fused.pending).max() > 1e-6) == (eta > 0)


# One demon, n = 2, α = 1/2, η = 1, λ = 1 (so κ_t = π_t for GTB and min(1, ρ_t) for
# Retrace: the two learners get the same κ). Every number is dyadic: exact in float64.
# step 0: φ=[1,0], φ̄=[0,1], r=1, γ=1/2, κ=1/2.  e=[1,0], δ=1, wᵀe=0: p=0,
#         θ=[1/2,0], w = ½(1·[1,0]) = [1/2,0].
# step 1: φ=[0,1], φ̄=[1,0], r=0, γ=1/2, κ=1/2.  e=[0,1]+½·½[1,0]=[1/4,1], pending part 0,
#         δ=½·½−0=1/4, wᵀe=1/8, wᵀφ=0, p=½·½·⅛=1/32,
#         θ=[1/2,0]+⅛[1/4,1]−(1/32)[1,0]=[1/2,1/8], w=[1/2,0]+½·¼[1/4,1]=[17/32,1/8].
# step 2: φ=[1,0], φ̄=[0,1], r=0, γ=0, κ=1.  θ'=θ+(1/32)·1·[1,0]=[17/32,1/8] (Touati's θ_2),
#         e=[1,0]+½[1/4,1]=[9/8,1/2], δ=−17/32, p=0 (γ=0),
#         θ=θ'+½(−17/32)[9/8,1/2]=[119/512,−1/128],
#         w=w+½(δe−(17/32)[1,0])=[−17/512,−1/128].
HAND_STEPS = [  # φ, ρ, r, γ, φ̄, π
    ([1.0, 0.0], 2.0, 1.0, 0.5, [0.0, 1.0], 0.5),
    ([0.0, 1.0], 0.5, 0.0, 0.5, [1.0, 0.0], 0.5),
    ([1.0, 0.0], 3.0, 0.0, 0.0, [0.0, 1.0], 1.0),
]
HAND_THETA = [[0.5, 0.0], [0.5, 0.125], [119 / 512, -1 / 128]]
HAND_W = [[0.5, 0.0], [17 / 32, 0.125], [-17 / 512, -1 / 128]]
HAND_PENDING = [0.0, 1 / 32, 0.0]
HAND_DELTA = [1.0, 0.25, -17 / 32]


@pytest.mark.parametrize("cls", LEARNERS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_hand_computed_steps(cls: type, backend: str) -> None:
    learner = cls(1, 2, 0.5, 1.0, 1.0, backend=backend)
    for k, (phi, rho, r, gamma, pbar, pi) in enumerate(HAND_STEPS):
        delta = learner.update(np.array(phi), rho, r, 0.0, gamma, np.array(pbar), pi=pi)
        assert delta.tolist() == [HAND_DELTA[k]]
        assert learner.theta.tolist() == [HAND_THETA[k]]
        assert learner.w.tolist() == [HAND_W[k]]
        assert learner.pending.tolist() == [HAND_PENDING[k]]


def _gq_twin(cls: type, stream: list, **kw: Any) -> tuple[list, list]:
    """Run cls and GQLambda side by side, GQLambda given ρ := κ_t/λ (π, or min(1, ρ))."""
    d, n = 4, 9
    ours, gq = cls(d, n, **kw), GQLambda(d, n, **kw)
    out_ours, out_gq = [], []
    for phi, rho, r, z, gamma, pbar, pi in stream:
        ratio = pi if cls is TreeBackupGQ else np.minimum(rho, 1.0)
        out_ours.append(ours.update(phi, rho, r, z, gamma, pbar, pi=pi))
        out_gq.append(gq.update(phi, ratio, r, z, gamma, pbar))
        out_ours.append(ours.theta.copy())
        out_gq.append(gq.theta.copy())
        out_ours.append(ours.e.copy())
        out_gq.append(gq.e.copy())
    return out_ours, out_gq


@pytest.mark.parametrize("cls", LEARNERS)
@pytest.mark.parametrize("phi_kind", KINDS)
def test_eta_zero_is_gq_lambda_with_the_cut_ratio_bit_for_bit(cls: type, phi_kind: str) -> None:
    stream = _stream(5, 30, 4, 9, phi_kind, "sparse1")
    a, b = _gq_twin(cls, stream, alpha=0.1, eta=0.0, lam=[0.0, 0.3, 0.9, 1.0])
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("cls", LEARNERS)
def test_retrace_with_rho_at_most_one_and_tree_backup_with_pi_one_are_gq(cls: type) -> None:
    """ρ ≤ 1 (Retrace) or π ≡ 1 (GTB): κ_t = λ ρ_t or λ, GQLambda(η = 0) given that ρ."""
    stream = _stream(6, 30, 4, 9, "dense2", "dense2")
    stream = [(*s[:1], s[1] / 4.0, *s[2:6], np.ones(4)) for s in stream]  # ρ ≤ 1, π = 1
    ours, gq = cls(4, 9, 0.1, 0.0, 0.9), GQLambda(4, 9, 0.1, 0.0, 0.9)
    for phi, rho, r, z, gamma, pbar, pi in stream:
        d1 = ours.update(phi, rho, r, z, gamma, pbar, pi=pi)
        d2 = gq.update(phi, rho if cls is RetraceGQ else pi, r, z, gamma, pbar)
        np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(ours.theta, gq.theta)


@pytest.mark.parametrize("cls", LEARNERS)
@pytest.mark.parametrize("phi_kind", ["dense1", "dense2"])
def test_lambda_zero_is_gq_zero_with_the_same_eta(cls: type, phi_kind: str) -> None:
    stream = _stream(7, 30, 4, 9, phi_kind, "dense2")
    a, b = _gq_twin(cls, stream, alpha=0.1, eta=0.5, lam=0.0)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("cls", LEARNERS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_state_and_checkpoints_continue_bit_for_bit(
    cls: type, backend: str, tmp_path: Path
) -> None:
    stream = _stream(8, 40, 3, 7, "dense2", "sparse1")
    whole = cls(3, 7, 0.1, 0.5, 0.9, backend=backend)
    _run(whole, stream)
    first = cls(3, 7, 0.1, 0.5, 0.9, backend=backend)
    _run(first, stream[:20])
    assert np.abs(first.pending).max() > 0
    twin = cls(**first.settings())
    twin.set_state(first.get_state())
    path = tmp_path / "learner.npz"
    checkpoint.save(first, path)
    loaded = checkpoint.load(path)
    assert type(loaded) is cls
    for resumed in (twin, loaded):
        _run(resumed, stream[20:])
        for name in ("theta", "w", "e", "pending"):
            np.testing.assert_array_equal(getattr(resumed, name), getattr(whole, name))
    restarted = cls(3, 7, 0.1, 0.5, 0.9, backend=backend)
    state = first.get_state()
    del state["pending"]
    with pytest.raises(ValueError, match="pending"):
        restarted.set_state(state)
    for bad in (np.zeros(2), np.full(3, np.nan), np.zeros(3, dtype=np.float32)):
        with pytest.raises(ValueError, match="pending"):
            restarted.set_state(first.get_state() | {"pending": bad})
    assert restarted.steps == 0 and not restarted.theta.any()
    whole.reset()
    assert not whole.pending.any() and not whole.theta.any() and whole.steps == 0


def _snapshot(learner: _BoundedTraceGQ) -> dict:
    return {k: np.copy(v) for k, v in learner.get_state().items() if v is not None}


@pytest.mark.parametrize("cls", LEARNERS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_divergence_is_transactional(cls: type, backend: str) -> None:
    d, n = 3, 4
    learner = cls(d, n, 0.1, 0.5, 0.9, backend=backend)
    _run(learner, _stream(9, 10, d, n, "dense2", "dense2"))
    assert learner.pending.any()
    before = _snapshot(learner)
    huge = np.ones((d, n))
    huge[1] = 1e200  # demon 1's δ e overflows
    with pytest.raises(FloatingPointError, match="demon 1"):
        learner.update(huge, 1.0, 0.0, 0.0, 0.9, np.ones(n), pi=0.5)
    after = _snapshot(learner)
    assert learner.steps == 10
    for key, value in before.items():
        np.testing.assert_array_equal(after[key], value, err_msg=key)
    resetting = cls(d, n, 0.1, 0.5, 0.9, backend=backend, on_divergence="reset")
    _run(resetting, _stream(9, 10, d, n, "dense2", "dense2"))
    kept = resetting.theta[[0, 2]].copy()
    delta = resetting.update(huge, 1.0, 0.0, 0.0, 0.9, np.ones(n), pi=0.5)
    assert resetting.last_reset.tolist() == [False, True, False]
    assert np.isnan(delta[1]) and np.isfinite(delta[[0, 2]]).all()
    assert resetting.pending[1] == 0.0 and not resetting.theta[1].any()
    assert not resetting.w[1].any() and not resetting.e[1].any()
    assert not np.array_equal(resetting.theta[[0, 2]], kept)


def test_argument_errors() -> None:
    tb = TreeBackupGQ(2, 3, 0.1, 0.1, 0.9)
    x = np.ones(3)
    with pytest.raises(ValueError, match=r"needs pi=π\(a_t\|s_t\)"):
        tb.update(x, 1.0, 0.0, 0.0, 0.9, x)
    with pytest.raises(ValueError, match=r"pi must be in \[0, 1\]; got 1.5"):
        tb.update(x, 1.0, 0.0, 0.0, 0.9, x, pi=1.5)
    with pytest.raises(ValueError, match=r"pi must be a scalar or have shape \(2,\)"):
        tb.update(x, 1.0, 0.0, 0.0, 0.9, x, pi=np.ones(3))
    with pytest.raises(TypeError, match="pi must be a real scalar"):
        tb.update(x, 1.0, 0.0, 0.0, 0.9, x, pi="0.5")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rho must be finite and >= 0"):
        tb.update(x, -1.0, 0.0, 0.0, 0.9, x, pi=0.5)
    assert tb.steps == 0 and not tb.theta.any()
    with pytest.raises(ValueError, match="trace_groups need eta = 0"):
        RetraceGQ(2, 3, 0.1, [0.0, 0.1], 0.9, trace_groups=[0, 0])
    grouped = RetraceGQ(2, 3, 0.1, 0.0, 0.9, trace_groups=[0, 0])
    grouped.w = np.ones((2, 3))
    with pytest.raises(ValueError, match="trace_groups in RetraceGQ need w ≡ 0"):
        grouped.update(x, 1.0, 0.0, 0.0, 0.9, x)
    with pytest.raises(ValueError, match="alpha must be finite and > 0"):
        RetraceGQ(2, 3, 0.0, 0.0, 0.9)
    with pytest.raises(ValueError, match="on_divergence"):
        TreeBackupGQ(2, 3, 0.1, 0.0, 0.9, on_divergence="ignore")


@pytest.mark.parametrize("cls", LEARNERS)
@pytest.mark.parametrize("eta", [0.0, 0.3])
def test_horde_passes_pi_and_shares_traces(cls: type, eta: float) -> None:
    """Horde(…, learner=cls) gives GTB(λ) π(a_t|s_t); share_traces=True (trace groups, lazy
    at η = 0) equals the plain path to rounding, and where η > 0 is a clear error."""
    from tests.test_checkpoint import _transitions

    lean, stop = ConstantPolicy([0.3, 0.7]), DeterministicPolicy(1, 2)
    questions = [
        discounted_return_question(lambda obs: float(obs[0]), 0.9, lean, "a"),
        discounted_return_question(lambda obs: float(obs[0] == 3), 0.9, lean, "b"),
        discounted_return_question(lambda obs: float(obs[0] == 1), 0.5, stop, "c"),
    ]

    def make(share: bool) -> Horde:
        return Horde(
            OneHotStateAction((4,), 2), questions, alpha=0.1, eta=eta, lam=0.8, learner=cls,
            share_traces=share,
        )  # fmt: skip

    plain = make(False)
    direct = cls(3, 8, 0.1, eta, 0.8)
    shared = make(True) if eta == 0.0 else None
    if eta > 0.0:
        with pytest.raises(ValueError, match="trace_groups need eta = 0"):
            make(True)
    for obs, a, b, nxt in _transitions(1, 300):
        step = plain.step(obs, a, b, nxt)
        pi = np.array([0.3, 0.3, 0.0]) if a == 0 else np.array([0.7, 0.7, 1.0])
        phi = np.zeros(8)
        phi[a * 4 + obs[0]] = 1.0
        pbar = np.zeros(8)
        pbar[nxt[0]], pbar[4 + nxt[0]] = 0.3, 0.7
        pbar_all = np.stack([pbar, pbar, np.eye(8)[4 + nxt[0]]])
        np.testing.assert_allclose(
            direct.update(phi, step.rho, step.cumulant, step.outcome, step.gamma, pbar_all, pi=pi),
            step.delta, rtol=1e-12, atol=1e-12,
        )  # fmt: skip
        if shared is not None:
            np.testing.assert_allclose(shared.step(obs, a, b, nxt).delta, step.delta, atol=1e-10)
    np.testing.assert_allclose(direct.theta, plain.theta, rtol=1e-12, atol=1e-12)
    assert np.abs(plain.theta).max() > 0.1


_FINGERPRINT = """
import hashlib, json
import numpy as np
from horde.learners import RetraceGQ, TreeBackupGQ
from tests.test_bounded import _stream
out = {}
for cls in (TreeBackupGQ, RetraceGQ):
    for kind in ("dense2", "sparse1"):
        learner = cls(4, 9, 0.05, 0.7, [0.0, 0.5, 0.9, 1.0])
        digest = hashlib.sha256()
        for args in _stream(3, 30, 4, 9, kind, kind):
            digest.update(learner.update(*args[:6], pi=args[6]).tobytes())
            digest.update(learner.last_theta_change_norm(2).tobytes())
        for name in ("theta", "w", "e", "pending"):
            digest.update(np.ascontiguousarray(getattr(learner, name)).tobytes())
        out[f"{cls.__name__}-{kind}"] = digest.hexdigest()
print(json.dumps(out))
"""


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 switches")
def test_the_bounded_kernel_gives_the_same_bits_on_another_cpu() -> None:
    """As tests/test_cpu_independence.py, for the bounded kernel (η > 0, dense and sparse)."""

    def run(extra_env: dict[str, str]) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k not in FOREIGN_CPU}
        env |= extra_env | {"PYTHONPATH": str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")}
        done = subprocess.run(
            [sys.executable, "-c", _FINGERPRINT], cwd=ROOT, env=env, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr
        return dict(json.loads(done.stdout.strip().splitlines()[-1]))

    here, there = run({}), run(FOREIGN_CPU)
    assert len(here) == 4 and here == there
