"""The introspective-curiosity study's report tables, from data/results.json alone
(``{{ table("curiosity_introspective.cells") }}``; see :mod:`experiments.report`)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from experiments.curiosity.tables import km_words
from experiments.curiosity_introspective.plot import BEHAVIOUR_WORDS, REWARD_WORDS

__all__ = ["bandit_arms", "baselines", "cells", "ratio_words", "selection", "versus_eq1_fixed"]

Record = dict[str, Any]
PHASES = ("from_scratch", "after_change")
SETTING_WORDS = {"single_demon": "single demon", "distractors": "distractors"}


def ratio_words(ratio: float | None) -> str:
    """A ratio of Kaplan–Meier medians, or "—" when a median lies beyond the phase's end."""
    return "—" if ratio is None else f"{ratio:.2f}×"


def _p(p: float | None) -> str:
    return "—" if p is None else f"{p:.2g}"


def cells(results: Record) -> pd.DataFrame:
    """Every reward × behaviour × setting: per phase, the robots converged, the Kaplan–Meier
    median with its interval, its ratio to the best alternation's, and the paired test against
    it after Holm (its verdict)."""
    study = results["curiosity_introspective"]
    columns = ["reward", "behaviour", "setting"]
    for phase in ("from scratch", "after change"):
        columns += [f"{phase}: converged", "KM median [95% CI]", "× best alt.", "vs best alt."]
    rows = []
    for key, by_setting in study["cells"].items():
        reward, behaviour = key.split(".")
        for setting, by_phase in by_setting.items():
            row = [REWARD_WORDS.get(reward, reward), BEHAVIOUR_WORDS.get(behaviour, behaviour),
                   SETTING_WORDS[setting]]  # fmt: skip
            for phase in PHASES:
                c = by_phase[phase]
                test = c["tests"]["vs_best_alternation"]
                row += [
                    f"{c['n_converged']}/{c['n_seeds']}",
                    km_words(c["km_median_steps"]),
                    ratio_words(c["km_median_ratio_to_best_alternation"]),
                    f"{c['verdict']['best_alternation']} (p_Holm {_p(test['p_holm'])})",
                ]
            rows.append(row)
    return pd.DataFrame(rows, columns=columns)


def baselines(results: Record) -> pd.DataFrame:
    """The square wave and the best alternation on the reported robots, per phase."""
    study = results["curiosity_introspective"]
    rows = []
    for phase, words in zip(PHASES, ("from scratch", "after the change"), strict=True):
        b = study["baselines"][phase]
        n = b["n_seeds"]
        alt = f"{b['best_alternation_n_converged']}/{n}"
        rows.append([words, f"`{b['best_alternation']}`", alt,
                     km_words(b["best_alternation_km_median_steps"]),
                     f"{b['square_wave_n_converged']}/{n}",
                     km_words(b["square_wave_km_median_steps"])])  # fmt: skip
    columns = ["phase", "best alternation", "converged", "KM median [95% CI]"]
    columns += ["square wave: converged", "KM median [95% CI]"]
    return pd.DataFrame(rows, columns=columns)


def selection(results: Record) -> pd.DataFrame:
    """The scale factor each reward × behaviour was given on the selection robots, and the
    scores it was chosen by (sum over both phases of the restricted mean convergence step)."""
    study = results["curiosity_introspective"]
    chosen = study["selection"]["chosen"]
    scores = study["selection_scores"]["scale_factor"]
    factors = list(next(iter(scores.values())))
    rows = []
    for key, by_factor in scores.items():
        reward, behaviour = key.split(".")
        row = [REWARD_WORDS.get(reward, reward), BEHAVIOUR_WORDS.get(behaviour, behaviour)]
        row += [f"{by_factor[f]['restricted_mean_steps_sum']:.0f}" for f in factors]
        row += [f"{chosen[f'scale_factor.{key}']:g}", f"{study['r_c_scale'][key]:.3g}"]
        rows.append(row)
    columns = ["reward", "behaviour", *[f"score at ×{f}" for f in factors]]
    columns += ["chosen factor", "r_c divided by"]
    return pd.DataFrame(rows, columns=columns)


def versus_eq1_fixed(results: Record) -> pd.DataFrame:
    """Each introspective reward × behaviour against the seed's fixed-α Eq. 1 under the same
    behaviour: per setting and phase, the robots on which it converged first and on which Eq. 1
    did (a censored robot loses; ties left out), and the paired sign test's verdict after Holm
    over this family."""
    family = results["curiosity_introspective"]["versus_eq1_fixed"]
    columns = ["reward", "behaviour"]
    slots = [(s, p) for s in SETTING_WORDS for p in PHASES]
    columns += [f"{SETTING_WORDS[s]}, {p.replace('_', ' ')}" for s, p in slots]
    rows: dict[str, list[str]] = {}
    for key, test in family["tests"].items():
        reward, behaviour, setting, phase = key.split(".")
        row = rows.setdefault(
            f"{reward}.{behaviour}",
            [REWARD_WORDS.get(reward, reward), BEHAVIOUR_WORDS.get(behaviour, behaviour)]
            + [""] * len(slots),
        )
        words = f"{test['wins_a']}–{test['wins_b']} {test['verdict']}"
        if test["p_holm"] is not None:
            words += f" (p_Holm {_p(test['p_holm'])})"
        row[2 + slots.index((setting, phase))] = words
    return pd.DataFrame(list(rows.values()), columns=columns)


def bandit_arms(results: Record) -> pd.DataFrame:
    """What the gradient bandit came to prefer: per reward, setting and phase, the probability
    of each arm at the phase's end (softmax of its preferences, mean over the robots), in
    percent."""
    study = results["curiosity_introspective"]
    rows, arms = [], None
    for key, by_setting in study["cells"].items():
        reward, behaviour = key.split(".")
        if behaviour != "curiosity_bandit":
            continue
        for setting, by_phase in by_setting.items():
            for phase in PHASES:
                shares = by_phase[phase].get("bandit_arm_probabilities")
                if shares is None:
                    continue
                arms = arms or list(shares)
                rows.append(
                    [REWARD_WORDS.get(reward, reward), SETTING_WORDS[setting],
                     phase.replace("_", " ")] + [f"{100 * shares[a]:.0f}" for a in arms]
                )  # fmt: skip
    columns = ["reward", "setting", "phase", *[f"`{a}` %" for a in arms or []]]
    return pd.DataFrame(rows, columns=columns)
