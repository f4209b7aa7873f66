r"""exp and log whose bits do not depend on the CPU.

numpy picks the SIMD kernel of ``np.exp`` and ``np.log`` by the CPU at run time (AVX-512 has
its own float64 kernels, other CPUs call the C library), and their last bits differ; a value
that reaches a data file must not (issue 18). These use only IEEE-754 operations whose result
is exactly rounded on every CPU: +, −, ×, ÷, ``rint``, ``ldexp`` and ``frexp``, one numpy ufunc
per operation (so no multiply–add is ever fused). They are within 2 ulp of the exact value,
not correctly rounded: the point is the same bits everywhere, not the last bit of accuracy.

- exp: x = k ln 2 + r with k = rint(x / ln 2) and |r| ≤ ln 2 / 2 (ln 2 split in two parts,
  the first with trailing zeros, so k · ln2_hi is exact; Cody & Waite 1980); e^r by its Taylor
  series to r¹⁷/17! (relative remainder below 2⁻⁶⁰), Horner's scheme; then 2^k e^r by
  ``ldexp``.
- log: x = m 2^e with m ∈ [1/√2, √2) and f = m − 1; log m = 2 atanh(s) = 2s + sR with
  s = f/(2 + f), |s| ≤ 0.172, and R = 2s²/3 + 2s⁴/5 + … to s²⁸; written f − (f²/2 − s(f²/2 + R))
  so that the large part f is added last (fdlibm's ``__ieee754_log``); log x = e ln 2 + log m.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["exp", "log"]

_LN2_HI = 6.93147180369123816490e-01  # 0x3FE62E42FEE00000: 32 trailing zero bits
_LN2_LO = 1.90821492927058770002e-10  # ln 2 − _LN2_HI
_INV_LN2 = 1.44269504088896338700e00
_EXP_MAX = 709.782712893383973096  # above: e^x overflows
_EXP_MIN = -745.13321910194110842  # below: e^x rounds to 0
#: 1/n! for n = 17, 16, …, 0 (Horner's order)
_EXP_TAYLOR = tuple(
    1.0 / float(np.prod(np.arange(1, n + 1, dtype=np.float64))) for n in range(17, -1, -1)
)
#: 2/(2j + 1) for j = 14, 13, …, 1
_ATANH_SERIES = tuple(2.0 / (2 * j + 1) for j in range(14, 0, -1))
_SQRT_HALF = 0.70710678118654752440


def exp(x: Any) -> NDArray[np.float64]:
    """e^x elementwise, float64, the same bits on every CPU (module docstring); ∞ above
    709.78, 0 below −745.13 and NaN for NaN, as ``np.exp``."""
    x = np.asarray(x, dtype=np.float64)
    inside = np.clip(np.nan_to_num(x, nan=0.0), _EXP_MIN, _EXP_MAX)
    k = np.rint(np.multiply(inside, _INV_LN2))
    r = np.subtract(np.subtract(inside, np.multiply(k, _LN2_HI)), np.multiply(k, _LN2_LO))
    p = np.full_like(r, _EXP_TAYLOR[0])
    for c in _EXP_TAYLOR[1:]:
        p = np.add(np.multiply(p, r), c)
    # 2^k e^r in two steps: k alone may pass the float's exponent range where the product fits
    half = np.floor_divide(k, 2).astype(np.int64)
    out = np.ldexp(np.ldexp(p, half), k.astype(np.int64) - half)
    out = np.where(x > _EXP_MAX, np.inf, out)
    out = np.where(x < _EXP_MIN, 0.0, out)
    return np.where(np.isnan(x), np.nan, out)


def log(x: Any) -> NDArray[np.float64]:
    """The natural log elementwise, float64, the same bits on every CPU (module docstring);
    −∞ at 0, ∞ at ∞ and NaN below 0 or for NaN, as ``np.log``."""
    x = np.asarray(x, dtype=np.float64)
    finite = np.isfinite(x) & (x > 0)
    m, e = np.frexp(np.where(finite, x, 1.0))  # m ∈ [0.5, 1)
    small = m < _SQRT_HALF
    m = np.where(small, np.multiply(m, 2.0), m)
    e = np.where(small, e - 1, e).astype(np.float64)
    f = np.subtract(m, 1.0)  # exact (Sterbenz)
    s = np.divide(f, np.add(f, 2.0))
    z = np.multiply(s, s)
    r = np.full_like(s, _ATANH_SERIES[0])
    for c in _ATANH_SERIES[1:]:
        r = np.add(np.multiply(r, z), c)
    r = np.multiply(r, z)  # R = 2s²/3 + 2s⁴/5 + …: log m = 2s + sR
    half_f2 = np.multiply(np.multiply(f, f), 0.5)
    # log m = f − (f²/2 − s (f²/2 + R)), with e ln 2 added as its two parts (fdlibm's order)
    inner = np.add(np.multiply(s, np.add(half_f2, r)), np.multiply(e, _LN2_LO))
    out = np.subtract(np.multiply(e, _LN2_HI), np.subtract(np.subtract(half_f2, inner), f))
    out = np.where(x == 0, -np.inf, out)
    out = np.where(np.isposinf(x), np.inf, out)
    return np.where(np.isnan(x) | (x < 0), np.nan, out)
