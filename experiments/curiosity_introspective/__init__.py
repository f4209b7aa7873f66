"""Curiosity that works? Learning-progress rewards from introspective learners (issue 22).

The curiosity study (:mod:`experiments.curiosity`) answered the seed's question with the seed's
Eq. 1 from a fixed-α demon. Here each curiosity behaviour (the curiosity Q-learner, the
gradient bandit, a blend of a quarter curiosity with the task reward) is driven by one reward
of the Linke et al. (2020) family, computed each step from *introspective* demons whose step
sizes adapt (Autostep; :mod:`experiments.curiosity.rewards`), beside the fixed-α Eq. 1 as the
baseline, in two settings: the seed's single time-to-stop demon and a horde with distractors
(demons predicting noise). The judged demon is always the fixed-α time-to-stop demon of every
behaviour, scored against the behaviour-free reference truth.

``study`` (settings, the two-stage sweep, the analysis), ``tables`` (the report's), ``plot``.
Outputs in ``data/curiosity_introspective/``: ``runs/*.json`` (one per run),
``results.json`` (``curiosity_introspective``) and ``metadata.json``.
"""
