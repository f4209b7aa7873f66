"""Argument checks shared by the library's classes (one wording for one kind of mistake)."""

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray


def describe(x: Any) -> str:
    """What ``x`` is, for an error message: an array's dtype and shape, else its type."""
    if isinstance(x, np.ndarray):
        return f"{x.dtype} array of shape {x.shape}"
    return type(x).__name__


def check_index_array(
    name: str, value: Any, shape: tuple[int | None, ...], limit: int, *, verb: str = "be"
) -> NDArray[np.int64]:
    """``value`` as a contiguous int64 array of ``shape`` (None: any size) with every entry in
    [0, ``limit``), or a ``ValueError`` naming ``name`` (``verb="return"`` for a callback's)."""
    ok_shape = (
        type(value) is np.ndarray
        and value.ndim == len(shape)
        and all(want is None or got == want for got, want in zip(value.shape, shape, strict=True))
    )
    if not ok_shape or value.dtype.kind not in "iu":
        wanted = ", ".join("k" if n is None else str(n) for n in shape)
        wanted = f"({wanted},)" if len(shape) == 1 else f"({wanted})"
        raise ValueError(
            f"{name} must {verb} an int array of shape {wanted}; got {describe(value)}"
        )
    if value.size and (value.min() < 0 or value.max() >= limit):
        raise ValueError(f"{name} must be in [0, {limit}); got {value.min()}..{value.max()}")
    return np.ascontiguousarray(value, dtype=np.int64)


def check_number(
    name: str, value: Any, low: float = -math.inf, high: float = math.inf, *, open_low: bool = False
) -> float:
    """``value`` as a float: a real number (else a ``TypeError``, for a bool too), finite and in
    [``low``, ``high``] (``(low, high]`` with ``open_low``), else a ``ValueError`` naming it."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name} must be a real number; got {type(value).__name__} {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite; got {value!r}")
    too_low = x <= low if open_low else x < low
    if too_low or x > high:
        if high == math.inf:
            wanted = f"{'>' if open_low else '>='} {low:g}"
        else:
            wanted = f"in {'(' if open_low else '['}{low:g}, {high:g}]"
        raise ValueError(f"{name} must be {wanted}; got {value!r}")
    return x


def check_positive_int(name: str, value: Any) -> int:
    """``value`` as an int ≥ 1, else a ``TypeError`` (a bool too) or ``ValueError`` naming it."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be a positive int; got {type(value).__name__} {value!r}")
    if value < 1:
        raise ValueError(f"{name} must be a positive int; got {value!r}")
    return int(value)
