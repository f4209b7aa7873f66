"""The learners at the bottom of the house: GQ(λ), true online GQ(λ), Autostep, and the
bounded-trace GTB(λ) and gradient Retrace(λ).

Each learns D demons' linear answers θ_d from one stream, with the same argument contract
(:meth:`GQLambda.update`). Their settings and state are data (``settings()``,
``get_state()``, ``set_state()``); :mod:`horde.checkpoint` writes and reads them.
"""

from __future__ import annotations

from horde.learners.autostep import AutostepGQLambda
from horde.learners.bounded import RetraceGQ, TreeBackupGQ
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda

__all__ = ["AutostepGQLambda", "GQLambda", "RetraceGQ", "TreeBackupGQ", "TrueOnlineGQLambda"]
