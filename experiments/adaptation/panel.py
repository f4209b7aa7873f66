"""Several learners on the very same robots' stream: a panel behind one ``learner=``.

The stream (:func:`experiments.common.stream.run_stream`) drives one learner through
``learner=``. A :class:`LearnerPanel` is such a learner that holds K members (a learner class
at one α each) of the B robots' demons and hands every update to all of them, so member k
learns exactly what it would learn alone with ``learner=`` its class at its α (members of one
class are rows of one learner, one α per block of rows). The stream sees
the first member (its θ, δ and ‖Δθ‖, the curiosity reward). That is the same stream for every
member because the task behaviour maximises the task reward alone (it never reads r_c), so the
robots' actions do not depend on the demon; the tests check a member against a run alone.

Members see one stream, so their comparison is paired: robot b's experience is the same for
every learner, and only the learning differs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.learners.autostep import AutostepGQLambda
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from horde.sparse import SparseFeatures
from horde.stopping import Learner, LearnerFactory

__all__ = [
    "AUTOSTEP_CAPPED_ALPHA_MAX",
    "AUTOSTEP_CAPPED_MU",
    "LEARNERS",
    "LearnerPanel",
    "Member",
    "panel_factory",
]

AUTOSTEP_CAPPED_MU = 0.1
"""μ of ``autostep_capped``: the learners branch's setting (:mod:`horde.autostep`'s docstring)"""
AUTOSTEP_CAPPED_ALPHA_MAX = 0.05
"""the step-size ceiling α_max of ``autostep_capped``, from the same place"""


def _autostep_capped(
    n_demons: int, n_features: int, alpha: ArrayLike, eta: ArrayLike, lam: ArrayLike
) -> Learner:
    return AutostepGQLambda(
        n_demons,
        n_features,
        alpha,
        eta,
        lam,
        mu=AUTOSTEP_CAPPED_MU,
        alpha_max=AUTOSTEP_CAPPED_ALPHA_MAX,
    )


LEARNERS: dict[str, Callable[..., Learner]] = {
    "gq": GQLambda,
    "true_online": TrueOnlineGQLambda,
    "autostep": AutostepGQLambda,
    "autostep_capped": _autostep_capped,
}
"""The study's learners by name: GQ(λ) (Maei & Sutton 2010, Fig. 1's), true online GQ(λ)
(van Hasselt, Mahmood & Sutton 2014), Autostep true online GQ(λ) (Mahmood et al. 2012) at
the paper's recommended μ = 0.01 and τ = 10⁴, and the same with μ = 0.1 and a ceiling
α_max = 0.05 on every step size (the learners branch's setting); each called ``(n_demons,
n_features, alpha, eta, lam)``, α being Autostep's initial step size α₀."""

Member = tuple[str, float]
"""(learner name, α)"""


class LearnerPanel:
    """K members (learner name, α) on the same B robots; the first one answers for the panel.

    Members of one learner class share one learner object whose rows are (α, robot) pairs,
    row i · B + b for the i-th α of that class and robot b, so a step costs one fused update
    per class, not one per member; the inputs are tiled over the α.
    """

    def __init__(
        self,
        members: Sequence[Member],
        n_demons: int,
        n_features: int,
        eta: ArrayLike,
        lam: ArrayLike,
    ) -> None:
        if not members:
            raise ValueError("members must hold at least one learner; got none")
        self.n_robots = n_demons
        names = list(dict.fromkeys(name for name, _ in members))
        alphas = {n: [a for m, a in members if m == n] for n in names}
        self.learners: list[Learner] = [
            LEARNERS[n](
                n_demons * len(alphas[n]),
                n_features,
                np.repeat(np.asarray(alphas[n], np.float64), n_demons),
                eta,
                lam,
            )
            for n in names
        ]
        self.copies = [len(alphas[n]) for n in names]
        slots = {n: 0 for n in names}
        self._where: list[tuple[int, int]] = []
        for name, _ in members:
            self._where.append((names.index(name), slots[name]))
            slots[name] += 1
        self.members = list(members)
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
    if arr.ndim == 0:
        return x
    return np.tile(arr, (copies,) + (1,) * (arr.ndim - 1))


def panel_factory(
    members: Sequence[Member],
) -> LearnerFactory:
    """A ``learner=`` factory building one member per (name, α); the stream's α is ignored
    (each member has its own), its η and λ are every member's."""
    for name, alpha in members:
        if name not in LEARNERS:
            raise ValueError(f"learner name must be one of {sorted(LEARNERS)}; got {name!r}")
        if not alpha > 0:
            raise ValueError(f"alpha must be > 0; got {alpha!r} for {name!r}")

    def build(
        n_demons: int, n_features: int, alpha: ArrayLike, eta: ArrayLike, lam: ArrayLike
    ) -> Learner:
        return cast(Learner, LearnerPanel(members, n_demons, n_features, eta, lam))

    return build
