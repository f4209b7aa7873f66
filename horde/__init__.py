"""horde: many off-policy GQ(λ) demons learning from one robot's sensorimotor stream.

Reproduces and extends Modayil, Pilarski, White, Degris & Sutton, "Off-Policy Knowledge
Maintenance for Robots" (the seed paper).
"""

from __future__ import annotations

from typing import Any

import gymnasium as _gym

from horde.encoding import FIG1_STATE, N_SEED_STATES, seed_state, stop_rho
from horde.features import FeatureFunction, OneHotStateAction, seed_features
from horde.horde import Horde, HordeStep
from horde.learners.autostep import AutostepGQLambda
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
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
from horde.stopping import StoppingDemons
from horde.truth import StoppingTime, empirical_stopping_steps, roll_out, stopping_steps
from horde.wheel import (
    ROTATE,
    STOP,
    SURFACES,
    Surface,
    WheelBatch,
    WheelParams,
    WheelState,
    make_params,
)

__version__ = "0.1.0"

__all__ = [
    "FIG1_STATE",
    "N_SEED_STATES",
    "ROTATE",
    "STOP",
    "SURFACES",
    "AutostepGQLambda",
    "ConstantPolicy",
    "DeterministicPolicy",
    "FeatureFunction",
    "GQLambda",
    "Horde",
    "HordeStep",
    "OneHotStateAction",
    "Policy",
    "Question",
    "SparseFeatures",
    "StoppingDemons",
    "StoppingTime",
    "Surface",
    "TrueOnlineGQLambda",
    "WheelBatch",
    "WheelEnv",
    "WheelParams",
    "WheelState",
    "__version__",
    "constant",
    "discounted_return_question",
    "empirical_stopping_steps",
    "make_params",
    "roll_out",
    "seed_features",
    "seed_state",
    "stop_rho",
    "stopping_steps",
    "stopping_time_question",
]

# The wheel environment is registered on import so that gymnasium.make("horde/Wheel-v0")
# works after ``import horde``. That needs gymnasium's registry, so gymnasium itself is
# imported here; the env's own module (horde.wheel_env) is loaded only when the env is made or
# ``horde.WheelEnv`` is first used.
if "horde/Wheel-v0" not in _gym.registry:
    _gym.register(id="horde/Wheel-v0", entry_point="horde.wheel_env:WheelEnv")


def __getattr__(name: str) -> Any:
    if name == "WheelEnv":
        from horde.wheel_env import WheelEnv

        return WheelEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
