"""The introspective-curiosity study (issue 22): its settings, its two-stage sweep (selection,
then the reported runs), its analysis and ``python -m experiments.curiosity_introspective``.

Stage 1 runs on selection seed ``selection_seed`` (never reported): every alternation, and every
reward × behaviour at each scale factor of the grid. Two choices are made there, by the rules
:data:`ALTERNATION_CRITERION` and :data:`SCALE_CRITERION`, and both are recorded in the data.
Stage 2 runs on the reported seed: every reward × behaviour at its chosen scale, in the single
demon setting (``clean``) and with distractors; the square wave; and the alternation chosen for
each phase. Every reported run has the same seed and batch, so robot b of one run and robot b of
another share their wheel's and their behaviour's random numbers (the reward's own stream is
spawned after every other one): the tests are paired sign tests by robot, log-rank beside.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, cast, get_args

import numpy as np

from experiments.common.files import command_line
from experiments.common.selection import selection_record, selection_seeds
from experiments.common.stats import holm, km_median, logrank, paired_sign_test, restricted_means
from experiments.curiosity.analysis import select_alternations
from experiments.curiosity.rewards import REWARDS, RewardName
from experiments.curiosity.run import run
from experiments.curiosity.settings import (
    PHASES,
    BehaviourName,
    Condition,
    RunSettings,
    make_behaviour,
)
from experiments.paths import RUNS_DIR
from horde.provenance import atomic_write_json, run_metadata, to_jsonable
from horde.sweep import EXECUTORS, RunSpec, load_results, run_sweep

__all__ = [
    "ALTERNATION_CRITERION",
    "MOONSHOT",
    "SCALE_CRITERION",
    "SETTINGS",
    "StudySettings",
    "analyse",
    "choose_scales",
    "console",
    "main",
]

Record = dict[str, Any]
#: the two settings of the issue: the seed's single time-to-stop demon, and a horde with
#: distractors (demons whose cumulant is noise that no behaviour can learn past)
SETTINGS: dict[str, Condition] = {
    "single_demon": "clean",
    "distractors": "distractors",
}
#: the level of the tests, on Holm-adjusted p-values
SIGNIFICANCE = 0.05
#: the moonshot: after the change, no slower than this times the best alternation's
#: Kaplan–Meier median, on at least MOONSHOT["min_converged"] of the reported robots, with and
#: without distractors, while the fixed-α Eq. 1 of the same behaviour misses it with distractors
MOONSHOT = {"max_ratio": 1.1, "min_converged": 27, "phase": "after_change"}

ALTERNATION_CRITERION = (
    "per phase (from scratch, after the change), the alternation whose demon's Fig. 1 state "
    "has the smallest restricted mean convergence step over the selection robots (a censored "
    "robot counts as the phase's length); ties broken by the smaller mean phase-mean error, "
    "then by the shorter period (the curiosity study's rule)"
)
SCALE_CRITERION = (
    "per reward and behaviour, in the single-demon setting, the scale factor whose demon's "
    "Fig. 1 state has the smallest sum over the two phases of the restricted mean convergence "
    "step over the selection robots (a censored robot counts as the phase's length); ties "
    "broken by the smaller mean phase-mean error, then by the factor nearest 1 (|log f|). "
    "The distractors setting uses the same factor."
)
FIXED = {
    "demon (alpha, lambda, eta)": "Fig. 1's settings, the judged demon of every behaviour",
    "introspective demons (alpha0, mu, alpha_max, rho_max)": (
        "the adaptation study's autostep_tuned, chosen on its own selection seed"
    ),
    "epsilon, band, min_hold_steps, phase lengths": "the curiosity study's",
    "curiosity_bandit (arms, block 100, step size 0.5), curiosity_q (gamma 0.9)": (
        "the curiosity study's, fixed by design"
    ),
    "n_distractors": "3 per robot, the curiosity study's",
}


@dataclass(frozen=True)
class StudySettings:
    """Curiosity from introspective learners against the best alternation; writes
    data/curiosity_introspective/."""

    run: RunSettings = field(default_factory=RunSettings)
    """settings shared by every run (its behaviour, condition, reward and scale are set here)"""
    rewards: tuple[RewardName, ...] = get_args(RewardName)
    """the curiosity rewards compared (eq1_fixed, the seed's Eq. 1 of the fixed-α demon, is
    the baseline)"""
    behaviours: tuple[BehaviourName, ...] = ("curiosity_q", "curiosity_bandit", "blend_25")
    """the behaviours that turn a reward into actions (blend_25: a quarter curiosity, three
    quarters task reward)"""
    alternations: tuple[BehaviourName, ...] = (
        "alternate_1", "alternate_2", "alternate_5", "alternate_10", "alternate_25",
        "alternate_50",
    )  # fmt: skip
    """the alternations the best one is chosen from (on the selection seed)"""
    scale_factors: tuple[float, ...] = (0.25, 1.0, 4.0)
    """the grid: r_c is divided by factor × the reward's default scale (RunSettings.r_c_scale)"""
    seed: int = 0
    """the seed of every reported run"""
    selection_seed: int = selection_seeds(1)[0]
    """the seed of every selection run (>= 1000, never reported)"""
    selection_batch_size: int = 10
    """robots per selection run"""
    out_dir: Path = RUNS_DIR / "curiosity_introspective"
    """where run files, results.json and metadata.json go"""
    executor: Literal["local", "serial", "submitit-local", "slurm"] = "local"
    """local (parallel processes), serial, submitit-local or slurm (:mod:`horde.sweep`)"""
    max_workers: int | None = 2
    """parallel processes for the local executor"""
    slurm_parameters: dict[str, Any] = field(default_factory=dict)
    """extra submitit parameters for executor="slurm" (e.g. slurm_partition)"""

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}; got {self.executor!r}")
        for group in ("rewards", "behaviours", "alternations", "scale_factors"):
            if not getattr(self, group):
                raise ValueError(f"{group} must name at least one; got {getattr(self, group)!r}")
        bad = [r for r in self.rewards if r not in REWARDS]
        if bad:
            raise ValueError(f"rewards must be among {list(REWARDS)}; got {bad}")
        for name in (*self.behaviours, *self.alternations):
            make_behaviour(name)
        if not all(b.startswith(("curiosity", "blend")) for b in self.behaviours):
            raise ValueError(f"behaviours must be curiosity behaviours; got {self.behaviours!r}")
        if not all(a.startswith("alternate_") for a in self.alternations):
            raise ValueError(f"alternations must be alternate_<h>; got {self.alternations!r}")
        if not all(isinstance(f, float | int) and f > 0 for f in self.scale_factors):
            raise ValueError(f"scale_factors must be > 0; got {self.scale_factors!r}")
        if self.selection_seed == self.seed or self.selection_seed < selection_seeds(1)[0]:
            raise ValueError(
                f"selection_seed must be >= {selection_seeds(1)[0]} and differ from seed; "
                f"got {self.selection_seed!r}"
            )
        if not isinstance(self.selection_batch_size, int) or self.selection_batch_size < 1:
            raise ValueError(
                f"selection_batch_size must be an int >= 1; got {self.selection_batch_size!r}"
            )

    def scaled(
        self, reward: RewardName, behaviour: BehaviourName, condition: Condition, factor: float
    ) -> RunSettings:
        """One run's settings: ``reward`` and ``behaviour`` with r_c divided by ``factor`` ×
        the reward's default scale."""
        base = dataclasses.replace(self.run, reward=reward, behaviour=behaviour)
        scale = factor * dataclasses.replace(base, curiosity_scale=None).r_c_scale
        return dataclasses.replace(base, condition=condition, curiosity_scale=scale)

    def selection_specs(self) -> list[RunSpec]:
        """Stage 1 (``select.<...>``): every alternation, and every reward × behaviour × scale
        factor in the single-demon setting, on ``selection_batch_size`` robots."""
        small = dataclasses.replace(self.run, batch_size=self.selection_batch_size)
        picked = dataclasses.replace(self, run=small)
        specs = [
            RunSpec(f"select.{a}", dataclasses.replace(small, behaviour=a), self.selection_seed)
            for a in self.alternations
        ]
        specs += [
            RunSpec(
                f"select.{r}.{b}.x{f:g}",
                picked.scaled(r, b, "clean", f),
                self.selection_seed,
            )
            for r in self.rewards
            for b in self.behaviours
            for f in self.scale_factors
        ]
        return specs

    def reported_specs(
        self, alternations: dict[str, str], scales: dict[str, float]
    ) -> list[RunSpec]:
        """Stage 2 on the reported seed: the square wave, each phase's chosen alternation, and
        every reward × behaviour at its chosen factor (``scales["<reward>.<behaviour>"]``) in
        both settings."""
        chosen = cast(list[BehaviourName], sorted(set(alternations.values())))
        baselines: list[BehaviourName] = ["square_wave_task", *chosen]
        specs = [
            RunSpec(name, dataclasses.replace(self.run, behaviour=name), self.seed)
            for name in baselines
        ]
        specs += [
            RunSpec(
                f"{r}.{b}.{setting}",
                self.scaled(r, b, condition, scales[f"{r}.{b}"]),
                self.seed,
            )
            for r in self.rewards
            for b in self.behaviours
            for setting, condition in SETTINGS.items()
        ]
        return specs


def _steps(r: Record, phase: str) -> list[int | None]:
    return list(r[phase]["fig1_state"]["convergence_step"])


def _horizon(r: Record, phase: str) -> int:
    return int(r[phase]["steps"])


def _restricted_mean(r: Record, phase: str) -> float:
    h = _horizon(r, phase)
    return float(restricted_means(_steps(r, phase), h, [h])[str(h)])


def _mean_error(r: Record, phase: str) -> float:
    return float(np.mean(r[phase]["fig1_state"]["mean_error"]))


def choose_scales(runs: dict[float, Record]) -> tuple[float, Record]:
    """A reward × behaviour's scale factor by :data:`SCALE_CRITERION` from ``{factor: result}``
    of its selection runs; returns the factor and the scores."""
    if not runs:
        raise ValueError("choose_scales needs at least one scale factor's run; got none")
    score = {
        f: {
            "restricted_mean_steps_sum": sum(_restricted_mean(r, p) for p in PHASES),
            "mean_error_mean": float(np.mean([_mean_error(r, p) for p in PHASES])),
        }
        for f, r in runs.items()
    }
    best = min(
        runs,
        key=lambda f: (score[f]["restricted_mean_steps_sum"], score[f]["mean_error_mean"],
                       abs(math.log(f))),
    )  # fmt: skip
    return best, {f"{f:g}": s for f, s in score.items()}


def _ratio(a: float | None, b: float | None) -> float | None:
    """``a / b`` of two Kaplan–Meier medians; None when either is beyond the horizon."""
    return None if a is None or b is None else a / b


#: a test's verdicts (:func:`_direction`)
VERDICTS = ("faster", "no_difference", "slower", "untested")


def _direction(test: Record) -> str:
    """A paired test after Holm: "faster" (significantly more robots won), "slower",
    "no_difference", or "untested" (every robot tied)."""
    if test["p_value"] is None:
        return "untested"
    if test["p_holm"] is None or test["p_holm"] >= SIGNIFICANCE:
        return "no_difference"
    return "faster" if test["wins_a"] > test["wins_b"] else "slower"


def _cell(r: Record, phase: str, rivals: dict[str, Record], alt: Record) -> Record:
    """One reward × behaviour × setting × phase: convergence, the Kaplan–Meier median and its
    ratio to the best alternation's, the paired tests against the rivals (Holm later)."""
    steps, h = _steps(r, phase), _horizon(r, phase)
    km = km_median(steps, h)
    alt_km = km_median(_steps(alt, phase), h)
    p = r[phase]
    cell: Record = {
        "n_seeds": len(steps),
        "n_converged": sum(s is not None for s in steps),
        "n_diverged": sum(0 <= d for d in r["diverged_at"]),
        "km_median_steps": km,
        "km_median_ratio_to_best_alternation": _ratio(km["median"], alt_km["median"]),
        "mean_error_mean": _mean_error(r, phase),
        "curiosity_reward_mean": float(np.mean(p["curiosity_reward"])),
        "late_curiosity_reward_mean": float(np.mean(p["late_curiosity_reward"])),
        "stop_fraction_mean": float(np.mean(p["stop_fraction"])),
        "tests": {
            f"vs_{role}": {
                **paired_sign_test(steps, _steps(other, phase)),
                "logrank_p": logrank(steps, _steps(other, phase), h)["p_value"],
            }
            for role, other in rivals.items()
        },
    }
    if p.get("bandit_arm_probabilities") is not None:
        cell["bandit_arm_probabilities"] = p["bandit_arm_probabilities"]
    return cell


def _meets(cell: Record) -> bool:
    ratio = cell["km_median_ratio_to_best_alternation"]
    return (
        ratio is not None
        and ratio <= MOONSHOT["max_ratio"]
        and cell["n_converged"] >= MOONSHOT["min_converged"]
    )


def analyse(
    reported: dict[str, Record], alternations: dict[str, str], rewards: tuple[str, ...],
    behaviours: tuple[str, ...],
) -> Record:  # fmt: skip
    """The reported part of ``curiosity_introspective``: the baselines, every cell with its
    tests and their Holm family, the verdicts (and how many cells of each setting and phase
    reached each verdict against the best alternation), and the moonshot's answer."""
    square = reported["square_wave_task"]
    baselines: Record = {}
    for phase in PHASES:
        h = _horizon(square, phase)
        baselines[phase] = {
            "best_alternation": alternations[phase],
            "best_alternation_km_median_steps": km_median(
                _steps(reported[alternations[phase]], phase), h
            ),
            "best_alternation_n_converged": sum(
                s is not None for s in _steps(reported[alternations[phase]], phase)
            ),
            "square_wave_km_median_steps": km_median(_steps(square, phase), h),
            "square_wave_n_converged": sum(s is not None for s in _steps(square, phase)),
            "n_seeds": len(_steps(square, phase)),
        }
    cells: Record = {}
    for r in rewards:
        for b in behaviours:
            for setting in SETTINGS:
                run_result = reported[f"{r}.{b}.{setting}"]
                for phase in PHASES:
                    alt = reported[alternations[phase]]
                    rivals = {"best_alternation": alt, "square_wave": square}
                    cell = _cell(run_result, phase, rivals, alt)
                    cells.setdefault(f"{r}.{b}", {}).setdefault(setting, {})[phase] = cell
    slots = {
        f"{key}.{setting}.{phase}.{kind}": test
        for key, by_setting in cells.items()
        for setting, by_phase in by_setting.items()
        for phase, cell in by_phase.items()
        for kind, test in cell["tests"].items()
    }
    family = {key: test["p_value"] for key, test in slots.items()}
    adjusted = holm(family)
    for key, test in slots.items():
        test["p_holm"] = adjusted[key]
    for by_setting in cells.values():
        for by_phase in by_setting.values():
            for cell in by_phase.values():
                cell["verdict"] = {
                    role.removeprefix("vs_"): _direction(t) for role, t in cell["tests"].items()
                }
                cell["meets_moonshot_bar"] = _meets(cell)
    against_alternation = {
        f"{key}.{setting}.{phase}": cell["verdict"]["best_alternation"]
        for key, by_setting in cells.items()
        for setting, by_phase in by_setting.items()
        for phase, cell in by_phase.items()
    }
    return {
        "baselines": baselines,
        "cells": cells,
        "verdict_counts": _verdict_counts(against_alternation),
        "holm": {"family_size": sum(p is not None for p in family.values()), "raw": family,
                 "adjusted": adjusted},
        "moonshot": moonshot(cells, rewards, behaviours),
        "versus_eq1_fixed": versus_eq1_fixed(reported, rewards, behaviours),
    }  # fmt: skip


def versus_eq1_fixed(
    reported: dict[str, Record], rewards: tuple[str, ...], behaviours: tuple[str, ...]
) -> Record | None:
    """Does introspection help? Each introspective reward against the seed's Eq. 1 from the
    fixed-α demon (``eq1_fixed``) under the same behaviour, in the same setting and phase, on
    the same robots: a paired sign test (log-rank beside), Holm over this family alone (a
    question apart from the comparison with the alternation, whose family it leaves as it
    is), its verdict ("faster": the introspective reward converges first on significantly more
    robots), and how many tests of each setting and phase reached each verdict. None when
    ``eq1_fixed`` was not run."""
    if "eq1_fixed" not in rewards:
        return None
    tests: Record = {}
    for r in rewards:
        if r == "eq1_fixed":
            continue
        for b in behaviours:
            for setting in SETTINGS:
                mine, fixed = reported[f"{r}.{b}.{setting}"], reported[f"eq1_fixed.{b}.{setting}"]
                for phase in PHASES:
                    steps, theirs = _steps(mine, phase), _steps(fixed, phase)
                    tests[f"{r}.{b}.{setting}.{phase}"] = {
                        **paired_sign_test(steps, theirs),
                        "logrank_p": logrank(steps, theirs, _horizon(mine, phase))["p_value"],
                    }
    adjusted = holm({key: t["p_value"] for key, t in tests.items()})
    for key, test in tests.items():
        test["p_holm"] = adjusted[key]
        test["verdict"] = _direction(test)
    verdicts = {key: t["verdict"] for key, t in tests.items()}
    return {
        "tests": tests,
        "family_size": sum(t["p_value"] is not None for t in tests.values()),
        "verdict_counts": _verdict_counts(verdicts),
        "verdict_totals": {v: sum(x == v for x in verdicts.values()) for v in VERDICTS},
    }


def _verdict_counts(verdicts: dict[str, str]) -> Record:
    """How many of ``verdicts`` (keyed ``….{setting}.{phase}``) reached each verdict, by
    setting and phase."""
    return {
        setting: {
            phase: {
                verdict: sum(
                    v == verdict
                    for key, v in verdicts.items()
                    if key.endswith(f".{setting}.{phase}")
                )
                for verdict in VERDICTS
            }
            for phase in PHASES
        }
        for setting in SETTINGS
    }


def moonshot(cells: Record, rewards: tuple[str, ...], behaviours: tuple[str, ...]) -> Record:
    """Does some introspective reward, with some behaviour, converge after the change within
    1.1× the best alternation on ≥ 27 robots in both settings, while the fixed-α Eq. 1 of the
    same behaviour does not with distractors? And which came closest: the smallest of the
    larger of its two settings' ratios after the change (a censored median counts as
    infinite), ties broken by more robots converged."""
    phase = MOONSHOT["phase"]
    candidates = []
    achieved = []
    for r in rewards:
        if r == "eq1_fixed":
            continue
        for b in behaviours:
            by_setting = {s: cells[f"{r}.{b}"][s][phase] for s in SETTINGS}
            ratios = [by_setting[s]["km_median_ratio_to_best_alternation"] for s in SETTINGS]
            worst = max(math.inf if x is None else x for x in ratios)
            converged = min(by_setting[s]["n_converged"] for s in SETTINGS)
            fixed = cells.get(f"eq1_fixed.{b}")
            fixed_misses = fixed is None or not _meets(fixed["distractors"][phase])
            if all(_meets(c) for c in by_setting.values()) and fixed_misses:
                achieved.append(f"{r}.{b}")
            candidates.append((worst, -converged, f"{r}.{b}"))
    if not candidates:
        return {"achieved": False, "by": [], "closest": None, **MOONSHOT}
    worst, neg_converged, key = min(candidates)
    return {
        **MOONSHOT,
        "achieved": bool(achieved),
        "by": achieved,
        "closest": key,
        "closest_worst_ratio": None if math.isinf(worst) else worst,
        "closest_min_converged": -neg_converged,
    }


def main(settings: StudySettings) -> Path:
    """Run (or resume) both stages, then write results.json and metadata.json."""
    out = settings.out_dir

    def sweep(specs: list[RunSpec], description: str) -> list[Path]:
        return run_sweep(run, specs, out / "runs", executor=settings.executor,
                         max_workers=settings.max_workers,
                         slurm_parameters=settings.slurm_parameters,
                         description=description)  # fmt: skip

    specs = settings.selection_specs()
    paths = sweep(specs, "selection")
    selected = dict(zip((s.name for s in specs), load_results(paths), strict=True))
    # the curiosity study's own rule (its SELECTION_CRITERION, ALTERNATION_CRITERION here)
    alternations, alt_scores = select_alternations(
        [selected[f"select.{a}"] for a in settings.alternations]
    )
    scales, scale_scores = {}, {}
    for r in settings.rewards:
        for b in settings.behaviours:
            key = f"{r}.{b}"
            runs = {f: selected[f"select.{key}.x{f:g}"] for f in settings.scale_factors}
            scales[key], scale_scores[key] = choose_scales(runs)
    report_specs = settings.reported_specs(alternations, scales)
    paths = sweep(report_specs, "reported")
    reported = dict(zip((s.name for s in report_specs), load_results(paths), strict=True))
    grid: dict[str, list[Any]] = {f"alternation.{p}": list(settings.alternations) for p in PHASES}
    grid |= {f"scale_factor.{k}": list(settings.scale_factors) for k in scales}
    chosen: dict[str, Any] = {f"alternation.{p}": alternations[p] for p in PHASES}
    chosen |= {f"scale_factor.{k}": f for k, f in scales.items()}
    content = {
        "curiosity_introspective": {
            "selection": selection_record(
                seeds=[settings.selection_seed],
                grid=grid,
                criterion=f"{ALTERNATION_CRITERION}. {SCALE_CRITERION}",
                chosen=chosen,
                fixed=FIXED,
                reported_seeds=[settings.seed],
            ),
            "selection_scores": {"alternation": alt_scores, "scale_factor": scale_scores},
            "selection_robots": settings.selection_batch_size,
            "reported_seeds": [settings.seed],
            "rewards": list(settings.rewards),
            "behaviours": list(settings.behaviours),
            "settings_compared": dict(SETTINGS),
            "r_c_scale": {
                f"{r}.{b}": settings.scaled(r, b, "clean", scales[f"{r}.{b}"]).r_c_scale
                for r in settings.rewards
                for b in settings.behaviours
            },
            **analyse(reported, alternations, settings.rewards, settings.behaviours),
            "settings": to_jsonable(settings.run),
        }
    }
    names = [s.name for s in (*specs, *report_specs)]
    written = atomic_write_json(out / "metadata.json", run_metadata(settings, settings.seed,
                                                                     runs=names))  # fmt: skip
    results = atomic_write_json(out / "results.json", content)
    shot = content["curiosity_introspective"]["moonshot"]
    print(f"moonshot reached: {shot['achieved']} {shot['by']}; closest: {shot['closest']} "
          f"(worse ratio {shot['closest_worst_ratio']})")  # fmt: skip
    print(f"wrote {len(names)} run files in {out / 'runs'}, {written} and {results}")
    return results


def console(args: list[str] | None = None) -> Path:
    """``python -m experiments.curiosity_introspective``: the settings from ``args`` (default:
    the command line), then :func:`main`."""
    prog = "python -m experiments.curiosity_introspective"
    return main(command_line(StudySettings, prog, args))
