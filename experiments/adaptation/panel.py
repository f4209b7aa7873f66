"""Several learners on the very same robots' stream: a panel behind the stream's ``learner=``.

Member k of a :class:`LearnerPanel` learns exactly what it would learn alone; the stream sees
the first member (its θ, δ and ‖Δθ‖, the curiosity reward), which changes nothing because the
task behaviour never reads r_c. So the comparison is paired: only the learning differs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.learners.autostep import AutostepGQLambda
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from horde.robot.stopping import Learner, LearnerFactory
from horde.sparse import SparseFeatures

#: The learner classes by name, each called ``(n_demons, n_features, alpha, eta, lam, **extra)``:
#: GQ(λ) (Maei & Sutton 2010, Fig. 1's), true online GQ(λ) (van Hasselt, Mahmood & Sutton
#: 2014) and Autostep true online GQ(λ) (Mahmood et al. 2012; α is its initial α₀, and a
#: member also sets its μ and ceiling α_max; τ = 10⁴, the paper's).
LEARNERS: dict[str, Callable[..., Learner]] = {
    "gq": GQLambda,
    "true_online": TrueOnlineGQLambda,
    "autostep": AutostepGQLambda,
}


@dataclass(frozen=True)
class Member:
    """One learner of a panel: its class (a key of :data:`LEARNERS`), α (Autostep: α₀) and,
    for Autostep only, μ, the ceiling α_max on every step size (``inf``: none) and the
    truncation ρ_max of ρ in its traces (None or ``inf``: none)."""

    kind: str
    alpha: float
    mu: float | None = None
    alpha_max: float | None = None
    rho_max: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in LEARNERS:
            raise ValueError(f"learner name must be one of {sorted(LEARNERS)}; got {self.kind!r}")
        if not self.alpha > 0:
            raise ValueError(f"alpha must be > 0; got {self.alpha!r} for {self.kind!r}")
        autostep = self.kind == "autostep"
        if autostep != (self.mu is not None) or autostep != (self.alpha_max is not None):
            raise ValueError(
                f"mu and alpha_max are set for autostep and only for it; got kind={self.kind!r}, "
                f"mu={self.mu!r}, alpha_max={self.alpha_max!r}"
            )
        if autostep and not (self.mu >= 0 and self.alpha_max > 0):  # type: ignore[operator]
            raise ValueError(
                f"autostep needs mu >= 0 and alpha_max > 0; got {self.mu!r}, {self.alpha_max!r}"
            )
        if self.rho_max is not None and not (autostep and self.rho_max > 0):
            raise ValueError(
                f"rho_max is set for autostep only, > 0; got kind={self.kind!r}, "
                f"rho_max={self.rho_max!r}"
            )

    def extra(self) -> dict[str, float]:
        """The class's keyword arguments beyond (α, η, λ)."""
        if self.kind != "autostep":
            return {}
        rho_max = float("inf") if self.rho_max is None else float(self.rho_max)
        return {"mu": float(self.mu), "alpha_max": float(self.alpha_max),  # type: ignore[arg-type]
                "rho_max": rho_max}  # fmt: skip


class LearnerPanel:
    """K members on the same B robots; the first one answers for the panel.

    The members of one learner class are rows of one learner, row i · B + b for its i-th
    member and robot b (one fused update per class; α, μ and α_max per row); the inputs are
    tiled over the members.
    """

    def __init__(
        self, members: Sequence[Member], n_demons: int, n_features: int, eta: ArrayLike,
        lam: ArrayLike,
    ) -> None:  # fmt: skip
        if not members:
            raise ValueError("members must hold at least one learner; got none")
        self.n_robots = n_demons
        names = list(dict.fromkeys(m.kind for m in members))
        of_kind = {n: [m for m in members if m.kind == n] for n in names}
        self.learners: list[Learner] = [
            LEARNERS[n](n_demons * len(of_kind[n]), n_features, *_per_row(of_kind[n], n_demons),
                        eta, lam, **_per_row_extra(of_kind[n], n_demons))
            for n in names
        ]  # fmt: skip
        self.copies = [len(of_kind[n]) for n in names]
        self.members = list(members)
        # member k: the learner of its class, and its slot there (earlier members of the class)
        self._where = [(names.index(m.kind), sum(o.kind == m.kind for o in members[:k]))
                       for k, m in enumerate(members)]  # fmt: skip
        self._first = self._rows(0)

    def _rows(self, k: int) -> tuple[int, slice]:
        g, i = self._where[k]
        return g, slice(i * self.n_robots, (i + 1) * self.n_robots)

    def member_theta(self, k: int) -> NDArray[np.float64]:
        """θ of member k, (B, n)."""
        g, rows = self._rows(k)
        return self.learners[g].theta[rows]

    @property
    def theta(self) -> NDArray[np.float64]:
        return self.member_theta(0)

    def update(
        self, phi: Any, rho: Any, r: Any, z: Any, gamma: Any, phi_bar: Any
    ) -> NDArray[np.float64]:
        """Update every member with the same robots' inputs; returns the first member's δ."""
        deltas = [
            learner.update(*(_tile(x, m) for x in (phi, rho, r, z, gamma, phi_bar)))
            for learner, m in zip(self.learners, self.copies, strict=True)
        ]
        g, rows = self._first
        return deltas[g][rows]

    def last_theta_change_norm(self, ord: float = 2) -> NDArray[np.float64]:
        g, rows = self._first
        return self.learners[g].last_theta_change_norm(ord)[rows]


def _per_row(members: Sequence[Member], n_robots: int) -> tuple[NDArray[np.float64]]:
    """α per row, member i's repeated over its ``n_robots`` robots."""
    return (np.repeat(np.asarray([m.alpha for m in members], np.float64), n_robots),)


def _per_row_extra(members: Sequence[Member], n_robots: int) -> dict[str, NDArray[np.float64]]:
    """The class's extra settings (Autostep's μ, α_max) per row, like :func:`_per_row`."""
    keys = members[0].extra().keys()
    return {k: np.repeat(np.asarray([m.extra()[k] for m in members], np.float64), n_robots)
            for k in keys}  # fmt: skip


def _tile(x: Any, copies: int) -> Any:
    """Per-robot input (B rows) repeated for ``copies`` α: (copies · B) rows."""
    if copies == 1:
        return x
    if isinstance(x, SparseFeatures):
        if x.indices.ndim == 1:
            return x
        values = None if x.values is None else np.tile(x.values, (copies, 1))
        return SparseFeatures(np.tile(x.indices, (copies, 1)), values, x.n_features)
    arr = np.asarray(x)
    return x if arr.ndim == 0 else np.tile(arr, (copies,) + (1,) * (arr.ndim - 1))


def panel_factory(members: Sequence[Member]) -> LearnerFactory:
    """A ``learner=`` factory building one learner per :class:`Member`; the stream's α is
    ignored, its η and λ are every member's."""
    for m in members:
        if not isinstance(m, Member):
            raise ValueError(f"members must be Member instances; got {m!r}")

    def build(n_demons: int, n_features: int, alpha: ArrayLike, eta: ArrayLike,
              lam: ArrayLike) -> Learner:  # fmt: skip
        return cast(Learner, LearnerPanel(members, n_demons, n_features, eta, lam))

    return build
