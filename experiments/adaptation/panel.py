"""Several learners on the very same robots' stream: a panel behind the stream's ``learner=``.

Member k of a :class:`LearnerPanel` learns exactly what it would learn alone; the stream sees
the first member (its θ, δ and ‖Δθ‖, the curiosity reward), which changes nothing because the
task behaviour never reads r_c. So the comparison is paired: only the learning differs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.learners.autostep import AutostepGQLambda
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from horde.robot.stopping import Learner, LearnerFactory
from horde.sparse import SparseFeatures

#: The study's learners by name, each called ``(n_demons, n_features, alpha, eta, lam)``:
#: GQ(λ) (Maei & Sutton 2010, Fig. 1's), true online GQ(λ) (van Hasselt, Mahmood & Sutton
#: 2014), Autostep true online GQ(λ) (Mahmood et al. 2012; α is its initial α₀) at the paper's
#: μ = 0.01 and τ = 10⁴, and the same with μ = 0.1 and every step size at most α_max = 0.05.
LEARNERS: dict[str, Callable[..., Learner]] = {
    "gq": GQLambda,
    "true_online": TrueOnlineGQLambda,
    "autostep": AutostepGQLambda,
    "autostep_capped": partial(AutostepGQLambda, mu=0.1, alpha_max=0.05),
}

#: (learner name, α)
Member = tuple[str, float]


class LearnerPanel:
    """K members (learner name, α) on the same B robots; the first one answers for the panel.

    The members of one learner class are rows of one learner, row i · B + b for its i-th α and
    robot b (one fused update per class); the inputs are tiled over the α.
    """

    def __init__(
        self, members: Sequence[Member], n_demons: int, n_features: int, eta: ArrayLike,
        lam: ArrayLike,
    ) -> None:  # fmt: skip
        if not members:
            raise ValueError("members must hold at least one learner; got none")
        self.n_robots = n_demons
        names = list(dict.fromkeys(name for name, _ in members))
        alphas = {n: [a for m, a in members if m == n] for n in names}
        self.learners: list[Learner] = [
            LEARNERS[n](n_demons * len(alphas[n]), n_features,
                        np.repeat(np.asarray(alphas[n], np.float64), n_demons), eta, lam)
            for n in names
        ]  # fmt: skip
        self.copies = [len(alphas[n]) for n in names]
        self.members = list(members)
        # member k: the learner of its class, and its slot there (earlier members of the class)
        self._where = [(names.index(n), sum(m == n for m, _ in members[:k]))
                       for k, (n, _) in enumerate(members)]  # fmt: skip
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
    return x if arr.ndim == 0 else np.tile(arr, (copies,) + (1,) * (arr.ndim - 1))


def panel_factory(members: Sequence[Member]) -> LearnerFactory:
    """A ``learner=`` factory building one member per (name, α); the stream's α is ignored,
    its η and λ are every member's."""
    for name, alpha in members:
        if name not in LEARNERS:
            raise ValueError(f"learner name must be one of {sorted(LEARNERS)}; got {name!r}")
        if not alpha > 0:
            raise ValueError(f"alpha must be > 0; got {alpha!r} for {name!r}")

    def build(n_demons: int, n_features: int, alpha: ArrayLike, eta: ArrayLike,
              lam: ArrayLike) -> Learner:  # fmt: skip
        return cast(Learner, LearnerPanel(members, n_demons, n_features, eta, lam))

    return build
