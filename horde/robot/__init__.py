"""The robot side: one Critterbot wheel and what is learnt and measured on it.

Above the horde core (:mod:`horde.horde`, :mod:`horde.questions`, :mod:`horde.features`,
:mod:`horde.sparse`, :mod:`horde.tiles`), which never imports it:

* :mod:`~horde.robot.wheel` (with its numba kernel ``_wheel_kernels``): the DC-motor physics,
  the encoder, and :class:`~horde.robot.wheel.WheelBatch`; its constants, with units and
  sources, in :mod:`~horde.robot.wheel_params`;
* :mod:`~horde.robot.wheel_env`: ``horde/Wheel-v0``, the Gymnasium env (extra ``horde[gym]``);
* :mod:`~horde.robot.encoding`: the seed's 16-state encoding and its features;
* :mod:`~horde.robot.behaviours`: batched behaviour policies with exact probabilities;
* :mod:`~horde.robot.truth`: physical ground truths rolled out in the simulator;
* :mod:`~horde.robot.stopping`: the seed's time-to-stop demon, batched over robots.
"""
