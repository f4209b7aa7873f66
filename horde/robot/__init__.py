"""The robot side, above the horde core (which never imports it): the Critterbot wheel
(``wheel``, ``wheel_params``, ``_wheel_kernels``), its Gymnasium env (``wheel_env``), the seed's
encoding, behaviour policies, physical ground truths (``truth``) and the time-to-stop demon."""
