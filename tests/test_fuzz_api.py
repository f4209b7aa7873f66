"""Fuzzing the public API (issue 13, item 4): random shapes, dtypes and values.

Every call must either work or raise ``ValueError``/``TypeError`` whose message names the
argument at fault; a rejected call changes nothing. Anything else (an ``IndexError``, a numba
error, a silent NaN) is a bug. ``make fuzz`` runs these with many more examples
(``HORDE_HYPOTHESIS_PROFILE=fuzz``, see ``tests/conftest.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from horde.features import FeatureFunction, OneHotStateAction
from horde.horde import Horde
from horde.learners.gq import GQLambda
from horde.questions import ConstantPolicy, Policy, Question, constant
from horde.robot.wheel import SURFACES, WheelBatch
from horde.sparse import SparseFeatures

pytestmark = pytest.mark.fuzz

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
ODD_SCALARS = st.one_of(
    FLOATS,
    st.integers(-(2**70), 2**70),
    st.booleans(),
    st.none(),
    st.text(max_size=3),
    st.complex_numbers(max_magnitude=10),
    st.just([1.0, 2.0]),
    st.just(object()),
)
#: Not a size: anything but an int (a giant int is a memory error, not a validation one).
NOT_A_SIZE = ODD_SCALARS.filter(lambda x: not isinstance(x, int) or isinstance(x, bool))
DTYPES = st.sampled_from(
    [
        np.float64,
        np.float32,
        np.float16,
        np.int64,
        np.int8,
        np.uint8,
        np.uint64,
        np.bool_,
        np.complex128,
        np.str_,
        object,
    ]
)


def _arrays(max_dims: int = 3, max_side: int = 5) -> st.SearchStrategy[np.ndarray]:
    """Arrays of any of DTYPES, 0 to max_dims dimensions, any values (NaN, inf, huge)."""

    def build(dtype: Any) -> st.SearchStrategy[np.ndarray]:
        shape = hnp.array_shapes(min_dims=0, max_dims=max_dims, min_side=0, max_side=max_side)
        if dtype is object:
            return shape.map(lambda s: np.full(s, None, dtype=object))
        if dtype is np.str_:
            return shape.map(lambda s: np.full(s, "a"))
        return hnp.arrays(np.dtype(dtype), shape)

    return DTYPES.flatmap(build)


def _call(fn: Callable[[], Any], names: Sequence[str], allowed: tuple[type, ...] = ()) -> Any:
    """Run fn; a ValueError/TypeError must name one of ``names``. Returns the result, or the
    exception if it was an allowed one."""
    try:
        return fn()
    except (ValueError, TypeError) as err:
        message = str(err)
        assert any(name in message for name in names), f"{type(err).__name__}: {message!r}"
        return err
    except allowed as err:
        return err


# --- SparseFeatures ---------------------------------------------------------------------------
INDEX_LIKE = st.one_of(
    _arrays(),
    st.lists(st.integers(-5, 40), max_size=6),
    st.lists(st.lists(st.integers(0, 40), max_size=3), max_size=3),  # possibly ragged
    ODD_SCALARS,
)
N_FEATURES_LIKE = st.one_of(
    st.integers(-3, 50),
    st.integers(2**62, 2**64),
    st.booleans(),
    FLOATS,
    st.none(),
    st.text(max_size=2),
    st.just(np.int32(7)),
    st.just(np.uint8(3)),
)


@given(indices=INDEX_LIKE, values=st.one_of(st.none(), _arrays(), ODD_SCALARS), n=N_FEATURES_LIKE)
def test_sparse_features_work_or_name_the_argument(indices: Any, values: Any, n: Any) -> None:
    out = _call(lambda: SparseFeatures(indices, values, n), ["indices", "values", "n_features"])
    if isinstance(out, Exception):
        return
    assert out.indices.dtype == np.int64 and out.indices.flags.c_contiguous
    assert out.indices.ndim in (1, 2)
    if out.indices.size:
        assert 0 <= out.indices.min() and out.indices.max() < out.n_features
    if out.values is not None:
        assert out.values.dtype == np.float64 and out.values.shape == out.indices.shape
        assert np.isfinite(out.values).all()
    if out.n_features <= 1000:
        dense = out.to_dense()
        assert dense.shape == out.shape
        # the sum may overflow to inf only if the values are huge; NaN never appears
        assert not np.isnan(dense).any() or (np.abs(out.values_or_ones()) > 1e307).any()


# --- GQLambda ---------------------------------------------------------------------------------
PARAM_LIKE = st.one_of(
    FLOATS,
    st.integers(-3, 3),
    _arrays(max_dims=2, max_side=4),
    ODD_SCALARS,
    st.lists(FLOATS, max_size=4),
)


@given(
    d=st.one_of(st.integers(-2, 4), NOT_A_SIZE),
    n=st.one_of(st.integers(-2, 6), NOT_A_SIZE),
    alpha=PARAM_LIKE,
    eta=PARAM_LIKE,
    lam=PARAM_LIKE,
    backend=st.sampled_from(["numba", "numpy", "jax", 1]),
)
def test_gq_lambda_construction_works_or_names_the_argument(
    d: Any, n: Any, alpha: Any, eta: Any, lam: Any, backend: Any
) -> None:
    names = ["n_demons", "n_features", "alpha", "eta", "lam", "backend"]
    out = _call(lambda: GQLambda(d, n, alpha=alpha, eta=eta, lam=lam, backend=backend), names)
    if isinstance(out, Exception):
        return
    assert out.theta.shape == (out.n_demons, out.n_features)
    assert (out.alpha > 0).all() and (out.eta >= 0).all()
    assert ((out.lam >= 0) & (out.lam <= 1)).all()
    assert np.isfinite(out.alpha).all() and np.isfinite(out.eta).all()


def _feature_like(d: int, n: int) -> st.SearchStrategy[Any]:
    sparse = st.builds(
        lambda idx, w, rows: SparseFeatures(
            np.tile(idx, (rows, 1)) if rows else idx,
            None if w is None else (np.tile(w, (rows, 1)) if rows else w),
            n,
        ),
        st.lists(st.integers(0, n - 1), min_size=2, max_size=2).map(np.array),
        st.one_of(st.none(), hnp.arrays(np.float64, 2, elements=st.floats(-10, 10))),
        st.sampled_from([0, d, d + 1]),
    )
    dense_ok = hnp.arrays(np.float64, st.sampled_from([(n,), (d, n)]), elements=st.floats(-10, 10))
    return st.one_of(
        dense_ok,
        sparse,
        _arrays(max_dims=2, max_side=n + 1),
        ODD_SCALARS,
        st.builds(lambda: SparseFeatures(np.array([0]), None, n + 1)),
    )


def _scalar_like(d: int) -> st.SearchStrategy[Any]:
    ok = st.one_of(st.floats(0, 1), hnp.arrays(np.float64, d, elements=st.floats(0, 1)))
    return st.one_of(ok, ok, FLOATS, _arrays(max_dims=2, max_side=d + 1), ODD_SCALARS)


@st.composite
def _update_case(draw: st.DrawFn) -> tuple[Any, ...]:
    d, n = draw(st.integers(1, 3)), draw(st.integers(1, 5))
    lam = draw(st.sampled_from([0.0, 0.7]))
    backend = draw(st.sampled_from(["numba", "numpy"]))
    args = (
        draw(_feature_like(d, n)),
        *(draw(_scalar_like(d)) for _ in range(4)),
        draw(_feature_like(d, n)),
    )
    return d, n, lam, backend, args


@given(case=_update_case(), warm=st.integers(0, 2))
def test_gq_lambda_update_works_or_names_the_argument_and_changes_nothing(
    case: tuple[Any, ...], warm: int
) -> None:
    d, n, lam, backend, args = case
    learner = GQLambda(d, n, alpha=0.1, eta=0.5, lam=lam, backend=backend)
    for _ in range(warm):
        learner.update(np.ones(n) / n, 1.0, 1.0, 0.0, 0.9, np.ones(n) / n)
    before = [learner.theta.copy(), learner.w.copy(), learner.e.copy(), learner.steps]
    names = ["phi", "rho", "r", "z", "gamma", "phi_bar"]
    out = _call(lambda: learner.update(*args), names, allowed=(FloatingPointError,))
    if isinstance(out, TypeError | ValueError):
        after = [learner.theta, learner.w, learner.e, learner.steps]
        for a, b in zip(before[:3], after[:3], strict=True):
            np.testing.assert_array_equal(a, b)
        assert before[3] == after[3]
    elif not isinstance(out, FloatingPointError):
        assert out.shape == (d,) and np.isfinite(out).all()
        assert np.isfinite(learner.theta).all() and np.isfinite(learner.w).all()


# --- Horde ------------------------------------------------------------------------------------
class Fuzzed(Policy):
    """A target policy whose output hypothesis chose."""

    def __init__(self, output: Any, n_actions: int) -> None:
        self.output, self.n_actions = output, n_actions

    def probabilities(self, observation: Any) -> Any:
        return self.output


class FuzzedFeatures(FeatureFunction):
    def __init__(self, output: Any, sparse: bool, n_features: int, n_actions: int) -> None:
        self.output, self.is_sparse = output, sparse
        self.n_features, self.n_actions = n_features, n_actions

    def active_indices(self, observation: Any) -> Any:
        return self.output

    def dense(self, observation: Any) -> Any:
        return self.output


@st.composite
def _horde_case(draw: st.DrawFn) -> tuple[Any, ...]:
    n_actions = draw(st.integers(1, 3))
    n_states = draw(st.integers(1, 4))
    good = OneHotStateAction((n_states,), n_actions)
    fuzzed = FuzzedFeatures(
        draw(_arrays(max_dims=2, max_side=n_actions * n_states + 1)),
        draw(st.booleans()),
        n_states * n_actions,
        n_actions,
    )
    features = draw(st.sampled_from([good, good, fuzzed]))
    ok_pi = st.lists(st.floats(0.01, 1), min_size=n_actions, max_size=n_actions).map(
        lambda x: np.array(x) / np.sum(x)
    )
    policy = draw(
        st.one_of(
            ok_pi.map(ConstantPolicy),
            ok_pi.map(lambda p: Fuzzed(p, n_actions)),
            st.one_of(_arrays(max_dims=1, max_side=n_actions + 1), ODD_SCALARS).map(
                lambda out: Fuzzed(out, n_actions)
            ),
        )
    )
    signal = st.one_of(
        st.floats(0, 1).map(constant),
        ODD_SCALARS.map(lambda v: lambda o, a, n: v),
        st.floats(0, 1).map(lambda v: lambda o, a, n: v),
    )
    questions = [
        Question(draw(signal), draw(signal), draw(signal), policy, name=f"q{i}")
        for i in range(draw(st.integers(1, 3)))
    ]
    obs = draw(
        st.one_of(
            st.integers(0, n_states - 1).map(lambda s: (s,)),
            st.integers(0, n_states - 1).map(lambda s: (s,)),
            ODD_SCALARS,
            st.just((n_states,)),
            st.just((0.5,)),
        )
    )
    action = draw(st.one_of(st.integers(-1, n_actions), ODD_SCALARS, st.just(np.int64(0))))
    b = draw(st.one_of(st.floats(0.01, 1), ODD_SCALARS, st.just(np.float32(0.5))))
    norm = draw(st.one_of(st.sampled_from([1, 2, np.inf, "inf"]), ODD_SCALARS))
    return features, questions, norm, obs, action, b


@given(case=_horde_case())
def test_horde_works_or_names_what_is_wrong(case: tuple[Any, ...]) -> None:
    features, questions, norm, obs, action, b = case
    names = ["norm", "questions", "features"]
    horde = _call(lambda: Horde(features, questions, alpha=0.1, eta=0.1, lam=0.5, norm=norm), names)
    if not isinstance(horde, Horde):
        return
    before = horde.theta.copy()
    step_names = [
        "action",
        "behaviour_probability",
        "observation",
        "question",
        "policy",
        "features",
        "state",
        "phi",
        "discretise",
    ]
    out = _call(lambda: horde.step(obs, action, b, (0,)), step_names)
    if isinstance(out, Exception):
        np.testing.assert_array_equal(horde.theta, before)
        assert horde.learner.steps == 0
        return
    assert np.isfinite(out.delta).all() and np.isfinite(out.curiosity)
    assert ((out.gamma >= 0) & (out.gamma <= 1)).all()


# --- WheelBatch -------------------------------------------------------------------------------
@given(
    surface=st.one_of(st.sampled_from(sorted(SURFACES)), ODD_SCALARS),
    batch_size=st.one_of(st.integers(-1, 4), st.floats(-1, 4), st.booleans()),
    control_period=st.one_of(st.none(), st.floats(1e-3, 1.0), FLOATS),
    noise=st.one_of(st.none(), st.floats(0, 0.2), FLOATS),
    rng=st.one_of(st.none(), st.integers(0, 2**32)),
    actions=st.one_of(st.integers(0, 1), _arrays(max_dims=2, max_side=5), ODD_SCALARS),
)
def test_wheel_batch_works_or_names_the_argument(
    surface: Any, batch_size: Any, control_period: Any, noise: Any, rng: Any, actions: Any
) -> None:
    names = ["surface", "batch_size", "control_period", "noise", "encoder_noise", "rng", "seed"]
    wheel = _call(
        lambda: WheelBatch(
            surface, batch_size, control_period=control_period, noise=noise, rng=rng
        ),
        names,
    )
    if not isinstance(wheel, WheelBatch):
        return
    before = wheel.state
    out = _call(lambda: wheel.step(actions), ["action"])
    if isinstance(out, Exception):
        for a, b in zip(before, wheel.state, strict=True):
            np.testing.assert_array_equal(a, b)
        return
    ticks, levels, info = out
    assert ticks.shape == levels.shape == (wheel.batch_size,)
    assert ((levels >= 0) & (levels <= 7)).all()
    assert np.isfinite(info["wheel_speed"]).all() and np.isfinite(info["current"]).all()


# Crashes the fuzzing above found in horde/robot/wheel.py, pinned here (fixed: they name the
# argument).
@pytest.mark.parametrize("batch_size", [None, "", "two"])
def test_wheel_batch_names_a_batch_size_that_is_not_a_number(batch_size: Any) -> None:
    with pytest.raises((ValueError, TypeError), match="batch_size"):
        WheelBatch("wood", batch_size)


@pytest.mark.parametrize("rng", [0.0, -1, "seed", 1.5])
def test_wheel_batch_names_a_bad_rng(rng: Any) -> None:
    with pytest.raises((ValueError, TypeError), match="rng"):
        WheelBatch("wood", 1, rng=rng)
