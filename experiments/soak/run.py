"""The soak's two runs, their checkpoints, the results file and its table (see
:mod:`experiments.soak`)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from experiments.common.files import command_line
from experiments.paths import REPO_ROOT
from experiments.report import markdown, render
from experiments.soak.monitor import Monitor
from experiments.soak.settings import RESULTS_NAME, LearnerName, SoakSettings
from horde._state import rng_state, saved_int, set_rng_state
from horde.checkpoint import load_state, remove_checkpoint, restore_parts, save_state
from horde.features import OneHotStateAction
from horde.horde import Horde
from horde.learners import GQLambda, RetraceGQ, TreeBackupGQ
from horde.progress import progress
from horde.provenance import atomic_write, atomic_write_json, machine_facts, run_metadata
from horde.questions import (
    ConstantPolicy,
    DeterministicPolicy,
    Question,
    constant,
    discounted_return_question,
)
from horde.robot.behaviours import TaskQLearning, sample_actions
from horde.robot.stopping import StoppingDemons
from horde.robot.truth import empirical_stopping_steps
from horde.robot.wheel import N_LEVELS, ROTATE, STOP, WheelBatch, desired_mode

TEMPLATE = REPO_ROOT / "paper" / "soak.md.j2"
#: The seed's desired mode over one period of its square wave (5 s ROTATE, 5 s STOP at 10 Hz).
_PERIOD = 100
MODES = [int(m) for m in desired_mode(np.arange(_PERIOD))]
RUNS = ("fig1_stream", "horde")
#: how far past its bound a demon's |θ| may end (issue 19: "past twice their bound")
BOUND_FACTOR = 2.0
PAST_KEY = "demons_beyond_twice_answer_bound"


class _StopTreeBackup(TreeBackupGQ):
    """GTB(λ) for the time-to-stop demon, whose target π = STOP is deterministic: π(a_t|s_t) =
    1{a_t = STOP} = 1{ρ_t > 0} (ρ_t = 1{a_t = STOP} / b(a_t|s_t)), so ``pi`` comes from ρ_t
    (:class:`~horde.robot.stopping.StoppingDemons` passes only ρ_t)."""

    def update(
        self, phi: Any, rho: Any, r: Any, z: Any, gamma: Any, phi_bar: Any, *, pi: Any = None
    ) -> np.ndarray:
        if pi is None:
            pi = (np.asarray(rho, dtype=np.float64) > 0).astype(np.float64)
        return super().update(phi, rho, r, z, gamma, phi_bar, pi=pi)


def learner_class(name: LearnerName, *, stream: bool = False) -> type[GQLambda]:
    """The learner ``name`` (:data:`~experiments.soak.settings.LEARNERS`); ``stream``: the one
    for the time-to-stop demon (tree backup with π from ρ)."""
    classes: dict[str, type[GQLambda]] = {
        "gq": GQLambda,
        "retrace": RetraceGQ,
        "tree_backup": _StopTreeBackup if stream else TreeBackupGQ,
    }
    if name not in classes:
        raise ValueError(f"learner must be one of {tuple(classes)}; got {name!r}")
    return classes[name]


class _SoakRun:
    """One robot of the Fig. 1 stream (its wheel, the learned square-wave task behaviour and
    its action draws, each from its own child of ``seed``) and what learns from it; ``parts``
    are what a checkpoint saves (:mod:`horde.checkpoint`)."""

    def __init__(self, seed: int, epsilon: float, step_size: float) -> None:
        wheel_seq, behaviour_seq, action_seq = np.random.SeedSequence(seed).spawn(3)
        self.wheel = WheelBatch("wood", 1, rng=np.random.default_rng(wheel_seq))
        self.behaviour = TaskQLearning(step_size=step_size, epsilon=epsilon)
        self.behaviour.reset(1, np.random.default_rng(behaviour_seq))
        self.action_rng = np.random.default_rng(action_seq)
        self.level = 0  # the velocity level the next step starts from
        self.parts: dict[str, Any] = {"run": self, "wheel": self.wheel, "behaviour": self.behaviour}

    def get_state(self) -> dict[str, Any]:
        return {"level": self.level, "action_rng": rng_state(self.action_rng)}

    def set_state(self, state: dict[str, Any]) -> None:
        self.level = int(state["level"])
        set_rng_state(self.action_rng, state.get("action_rng"), "action_rng")


class Fig1Stream(_SoakRun):
    """The time-to-stop demon on one robot's Fig. 1 stream."""

    name = "fig1_stream"

    def __init__(self, settings: SoakSettings) -> None:
        super().__init__(settings.seed, settings.epsilon, settings.behaviour_step_size)
        demon = settings.stream_demon
        self.demons = StoppingDemons(
            1, demon.alpha, demon.eta, demon.lam,
            learner=learner_class(settings.learner, stream=True),
        )  # fmt: skip
        self.parts["demons"] = self.demons
        self._rows = np.zeros(1, np.int64)

    def step(self, t: int, uniform: np.ndarray) -> None:
        mode_t, mode_tp1 = MODES[t % _PERIOD], MODES[(t + 1) % _PERIOD]
        state = np.array([2 * self.level + mode_t])
        probabilities = self.behaviour.probabilities(state, t)
        action = sample_actions(probabilities, uniform)
        b = probabilities[self._rows, action]
        ticks, next_level, _ = self.wheel.step(action)
        next_state = 2 * next_level + mode_tp1
        self.demons.update(state, action, b, ticks, next_state)
        task_reward = (action == mode_t).astype(np.float64)
        self.behaviour.observe(state, action, task_reward, self.demons.curiosity(), next_state, t)
        self.level = int(next_level[0])

    def theta(self) -> np.ndarray:
        return self.demons.learner.theta

    def extra(self) -> dict[str, Any]:
        return {
            "prediction_level7_stop": float(self.demons.stop_values()[0, 2 * 7 + STOP]),
            "largest_true_answer": largest_stream_answer(),
        }


def largest_stream_answer(n_rollouts: int = 100) -> float:
    """The largest true answer of the time-to-stop demon on either surface: from the steady
    ROTATE speed, the most steps over ``n_rollouts`` encoder phases until a zero reading with
    STOP held (:func:`~horde.robot.truth.empirical_stopping_steps`), plus one: Q(s, ROTATE) =
    1 + E[steps to stop after one more ROTATE], and no wheel state spins faster than steady."""
    longest = 0
    for surface in ("wood", "suspended"):
        noise = WheelBatch(surface, 1, rng=np.random.default_rng(0)).params.encoder_noise
        counts = empirical_stopping_steps(surface, n_seeds=n_rollouts, noise=noise).counts
        longest = max(longest, *counts)
    return float(1 + longest)


class _HordeRun(_SoakRun):
    """A ``horde_questions``-demon :class:`~horde.horde.Horde` on the same kind of stream."""

    name = "horde"

    def __init__(self, settings: SoakSettings) -> None:
        super().__init__(settings.seed + 1, settings.horde_epsilon, settings.behaviour_step_size)
        demon = settings.horde_demon
        learner = learner_class(settings.learner)
        self.horde = Horde(
            OneHotStateAction((8, 2), 2), horde_questions(settings.horde_questions),
            alpha=demon.alpha, eta=demon.eta, lam=demon.lam, learner=learner,
            # one trace per (π, γ, λ): the grouped kernel, the same bits; the bounded learners
            # have no grouped kernel with a gradient correction (η > 0)
            share_traces=learner is GQLambda or demon.eta == 0,
        )  # fmt: skip
        self.answer_bounds = answer_bounds(settings.horde_questions)
        self.parts["horde_learner"] = self.horde.learner  # a Horde's only state
        self._zero = np.zeros(1)

    def step(self, t: int, uniform: np.ndarray) -> None:
        mode_t, mode_tp1 = MODES[t % _PERIOD], MODES[(t + 1) % _PERIOD]
        state = np.array([2 * self.level + mode_t])
        probabilities = self.behaviour.probabilities(state, t)
        action = sample_actions(probabilities, uniform)
        a = int(action[0])
        _, next_level, _ = self.wheel.step(action)
        next_obs = (int(next_level[0]), mode_tp1)
        self.horde.step((self.level, mode_t), a, float(probabilities[0, a]), next_obs)
        task_reward = np.array([float(a == mode_t)])
        next_state = np.array([2 * next_obs[0] + next_obs[1]])
        self.behaviour.observe(state, action, task_reward, self._zero, next_state, t)
        self.level = next_obs[0]

    def theta(self) -> np.ndarray:
        return self.horde.theta

    def extra(self) -> dict[str, Any]:
        """The demon with the largest |θ| at the end, the bound on its true answer, and the
        demons that end past twice their bound (:func:`demons_past_bound`)."""
        largest = np.abs(self.horde.theta).max(axis=1)
        i = int(largest.argmax())
        past = demons_past_bound(self.horde.theta, self.answer_bounds)
        bounds = np.asarray(self.answer_bounds)
        positive = bounds > 0
        return {
            "largest_theta_demon": self.horde.questions[i].name,
            "largest_theta_demon_answer_bound": self.answer_bounds[i],
            "demons_beyond_twice_answer_bound": int(past.sum()),
            "demons_beyond_twice_answer_bound_names": [
                self.horde.questions[d].name for d in np.flatnonzero(past)
            ],
            # over the demons with a bound > 0 (a 0 bound is past it at any θ ≠ 0, counted above)
            "max_abs_theta_over_bound": round(
                float((largest[positive] / bounds[positive]).max()), 6
            ),
        }


def demons_past_bound(
    theta: np.ndarray, bounds: list[float] | np.ndarray, factor: float = BOUND_FACTOR
) -> np.ndarray:
    """(D,) bool: whether demon d's largest |θ_d,i| exceeds ``factor`` × ``bounds[d]``.

    With one-hot features each θ_d,i is demon d's answer for one (state, action), so no exact
    θ exceeds the bound (:func:`answer_bounds`); ``theta`` is (D, n)."""
    theta, bounds = np.asarray(theta), np.asarray(bounds, dtype=np.float64)
    if theta.ndim != 2 or bounds.shape != (theta.shape[0],):
        raise ValueError(
            f"theta must be (D, n) and bounds (D,); got shapes {theta.shape} and {bounds.shape}"
        )
    return np.abs(theta).max(axis=1) > factor * bounds


def checkpoint_path(settings: SoakSettings, name: str) -> Path:
    """Where the run ``name`` (``fig1_stream`` or ``horde``) keeps its checkpoint."""
    return settings.out_dir / f"soak_checkpoint_{name}.npz"


def _soak(run: Fig1Stream | _HordeRun, settings: SoakSettings, total: int) -> dict[str, Any]:
    """Drive ``run`` for ``total`` steps in chunks of ``memory.sample_every`` (one block of
    action uniforms, one memory and θ sample each), saving a checkpoint every
    ``checkpoint_every`` steps; resume from the run's checkpoint if there is one (valid for
    these settings but out_dir, table and checkpoint_every), or return its finished result."""
    monitor = Monitor(settings.memory, run.theta)
    parts = {**run.parts, "monitor": monitor}
    path, kind = checkpoint_path(settings, run.name), f"soak {run.name}"
    skip = ("out_dir", "table", "checkpoint_every", "beside")
    identity = {k: v for k, v in dataclasses.asdict(settings).items() if k not in skip}
    saved = load_state(path, kind, identity)
    first = 0
    if saved is not None:
        done = saved.get("progress", {})
        if isinstance(done.get("result"), dict):
            return dict(done["result"])  # the run had finished before the interruption
        restore_parts(path, {k: v for k, v in saved.items() if k != "progress"}, parts)
        try:
            first = saved_int(done, "next_step")
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from err
    chunk, every = settings.memory.sample_every, settings.checkpoint_every

    def save(next_step: int) -> None:
        states = {name: part.get_state() for name, part in parts.items()}
        states["progress"] = {"next_step": next_step, "result": None}
        save_state(path, kind, identity, states)

    if every:
        # Save once before the memory at start is read: the first save makes its buffers (the
        # archive's, zlib's; about 1.5 MB), as warm-up makes the kernels.
        save(first)
    uniforms = np.empty((chunk, 1))  # reused: nothing is allocated per chunk after warm-up
    monitor.begin_segment(first)
    for t0 in progress(range(first, total, chunk), desc=run.name, unit="chunk"):
        run.wheel.set_surface("wood" if t0 < total // 2 else "suspended")
        n = min(chunk, total - t0)
        run.action_rng.random(out=uniforms[:n])
        for k in range(n):
            run.step(t0 + k, uniforms[k])
        monitor.sample(t0 + n)
        if every and (t0 + n) % every == 0 and t0 + n < total:
            save(t0 + n)
    result = {**monitor.result(total, run.theta()), **run.extra()}
    if every:  # a later interruption (in the other run) must not redo this one
        save_state(path, kind, identity, {"progress": {"next_step": total, "result": result}})
    return result


def run_fig1_stream(settings: SoakSettings) -> dict[str, Any]:
    """The time-to-stop demon on one robot's Fig. 1 stream for ``stream_steps`` steps."""
    return _soak(Fig1Stream(settings), settings, settings.stream_steps)


def run_horde(settings: SoakSettings) -> dict[str, Any]:
    """A ``horde_questions``-demon :class:`~horde.horde.Horde` on ``horde_steps`` steps."""
    return _soak(_HordeRun(settings), settings, settings.horde_steps)


#: the horde's discounts, cycled through in blocks of three questions (one per policy)
HORDE_GAMMAS = (0.0, 0.5, 0.8, 0.9, 0.95)


def _question_plan(i: int) -> tuple[int, float, float | None]:
    """Question i's policy index (STOP, ROTATE, uniform), γ, and constant cumulant (None: the
    next velocity level, a tenth of the questions)."""
    gamma = HORDE_GAMMAS[(i // 3) % len(HORDE_GAMMAS)]
    return i % 3, gamma, None if i % 10 == 0 else float((i % 7) - 3)


def horde_questions(n: int) -> list[Question]:
    """``n`` questions over the seed's state (velocity level, desired mode): a tenth nexting the
    next level, the rest constant cumulants; π cycling through STOP, ROTATE and uniform."""
    policies = [
        DeterministicPolicy(STOP, 2, name="STOP"),
        DeterministicPolicy(ROTATE, 2, name="ROTATE"),
        ConstantPolicy([0.5, 0.5], name="uniform"),
    ]
    out = []
    for i in range(n):
        p, gamma, r = _question_plan(i)
        policy = policies[p]
        if r is None:
            name = f"level-{policy.name}-{gamma}"
            out.append(discounted_return_question(lambda o: float(o[0]), gamma, policy, name=name))
        else:
            out.append(Question(constant(r), constant(0.0), constant(gamma), policy, f"r{r}-{i}"))
    return out


def answer_bounds(n: int) -> list[float]:
    """max |cumulant| / (1 − γ) of each of :func:`horde_questions`' ``n`` questions: no true
    answer, and so no exact θ of one-hot features, is larger in magnitude."""
    plans = [_question_plan(i) for i in range(n)]
    return [(N_LEVELS - 1 if r is None else abs(r)) / (1.0 - gamma) for _, gamma, r in plans]


def format_mb(n_bytes: float | None) -> str:
    return "n/a" if n_bytes is None else f"{n_bytes / 1e6:.2f}"


def format_kb(n_bytes: float | None) -> str:
    return "n/a" if n_bytes is None else f"{n_bytes / 1e3:+.0f}"


#: how the table names each learner
LEARNER_LABELS = {"gq": "GQ(λ)", "retrace": "gradient Retrace", "tree_backup": "GTB(λ)"}


def learner_of(results: dict[str, Any]) -> str:
    """The learner a results file ran (``gq`` for files written before the setting)."""
    return str(results["settings"].get("learner", "gq"))


def runs(results: dict[str, Any]) -> pd.DataFrame:
    """One row per run: its length, speed, memory and whether it stayed finite and flat."""
    labels = {
        "fig1_stream": "Fig. 1 stream (time-to-stop demon, one robot)",
        "horde": f"Horde of {results['settings']['horde_questions']} demons",
    }
    return pd.DataFrame(
        {
            "learner": LEARNER_LABELS[learner_of(results)],
            "run": label,
            "steps": f"{r['steps']:,}",
            "wall time [s]": f"{r['wall_time_s']:.0f}",
            "µs/step": f"{r['us_per_step']:.1f}",
            "memory at start [MB]": format_mb(r["rss_start_bytes"]),
            "memory at end [MB]": format_mb(r["rss_end_bytes"]),
            "growth [kB]": format_kb(r["rss_growth_bytes"]),
            "peak growth [kB]": format_kb(r["rss_peak_growth_bytes"]),
            "max abs θ": f"{r['max_abs_theta']:.4g}",
            "finite": "yes" if r["finite"] else "NO",
            "memory flat": "yes" if r["memory_flat"] else "NO",
        }
        for key, label in labels.items()
        for r in [results[key]]
    )


def beside_results(results: dict[str, Any]) -> dict[str, Any] | None:
    """The results file ``results`` names in ``settings.beside`` (repo-relative), if it exists
    and ran another learner; else None."""
    name = results["settings"].get("beside")
    path = None if name is None else REPO_ROOT / name
    if path is None or not path.exists():
        return None
    other: dict[str, Any] = json.loads(path.read_text())
    return None if learner_of(other) == learner_of(results) else other


def differing_settings(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """The settings two results files ran with differently (not where they wrote, nor how
    often they saved; a file from before a setting had its default)."""
    defaults = {"learner": "gq", "beside": None}
    skip = ("out_dir", "table", "checkpoint_every", "beside")
    # files written before memory had its own group hold its fields flat
    sa, sb = (defaults | r["settings"] | r["settings"].get("memory", {}) for r in (a, b))
    sa.pop("memory", None), sb.pop("memory", None)
    return [k for k in sorted(sa.keys() | sb.keys()) if k not in skip and sa.get(k) != sb.get(k)]


def knowledge(files: list[dict[str, Any]], largest_answer: float) -> pd.DataFrame:
    """One row per learner: the horde's demons past twice their bound and its largest
    |θ| / bound; the stream's largest sampled |θ| against twice its largest true answer
    (``largest_answer``, the same wheel for every learner)."""
    rows = []
    for r in files:
        horde, stream = r["horde"], r["fig1_stream"]
        over = horde.get("max_abs_theta_over_bound")
        sampled = stream["max_abs_theta_sampled"]
        rows.append({
            "learner": LEARNER_LABELS[learner_of(r)],
            "stream, horde steps": f"{stream['steps']:,}, {horde['steps']:,}",
            f"horde demons past {BOUND_FACTOR:g}× bound": f"{horde[PAST_KEY]}"
            f" of {r['settings']['horde_questions']}",
            "horde max abs θ / bound": "n/a" if over is None else f"{over:.3g}",
            "stream largest sampled abs θ": f"{sampled:.4g}",
            f"stream: within {BOUND_FACTOR:g}× largest answer ({BOUND_FACTOR * largest_answer:g})":
            "yes" if sampled <= BOUND_FACTOR * largest_answer else "NO",
        })  # fmt: skip
    return pd.DataFrame(rows)


def render_table(results: dict[str, Any]) -> str:
    """``paper/soak.md`` from the results file's content and the file it names in
    ``settings.beside`` (template ``paper/soak.md.j2``)."""
    s = results["settings"]
    other = beside_results(results)
    files = [results] if other is None else [other, results]
    largest_answer = results["fig1_stream"].get("largest_true_answer")
    # the runs that were stopped and resumed, with their number of processes
    resumed = {
        k: len(results[k]["segments"]) for k in RUNS if len(results[k].get("segments", ())) > 1
    }
    extra = {
        "runs": markdown(pd.concat([runs(r) for r in files], ignore_index=True)),
        "knowledge": None if largest_answer is None else markdown(knowledge(files, largest_answer)),
        "learner": LEARNER_LABELS[learner_of(results)],
        "beside": None
        if other is None
        else {
            "learner": LEARNER_LABELS[learner_of(other)],
            "file": s["beside"],
            "commit": other["metadata"]["git_commit"],
            "differs_in": differing_settings(other, results),
        },
        "bound_factor": BOUND_FACTOR,
        "memory": s.get("memory", s),  # results written before memory had its own group
        "full": SoakSettings(),
        "resumed": resumed,
    }
    return render(TEMPLATE.read_text(), results | extra, TEMPLATE.parent)


def main(settings: SoakSettings) -> dict[str, Any]:
    """Run both soaks, write the results file and the table; raise if memory grew."""
    # the commit the run started from, and the machine its wall times were measured on
    metadata = {**run_metadata(settings, settings.seed), **machine_facts()}
    results: dict[str, Any] = {
        "fig1_stream": run_fig1_stream(settings),
        "horde": run_horde(settings),
        "settings": metadata["settings"],
        "metadata": metadata,
    }
    atomic_write_json(settings.out_dir / RESULTS_NAME, results)
    table = render_table(results)
    atomic_write(settings.table, lambda tmp: tmp.write_text(table))
    for key in RUNS:  # the soak is done: nothing to resume
        remove_checkpoint(checkpoint_path(settings, key))
    for key in RUNS:
        r = results[key]
        print(
            f"{key}: {r['steps']:,} steps in {r['wall_time_s']:.0f} s "
            f"({r['us_per_step']:.1f} µs/step); memory {format_mb(r['rss_start_bytes'])} -> "
            f"{format_mb(r['rss_end_bytes'])} MB (growth {format_kb(r['rss_growth_bytes'])} kB, "
            f"peak {format_kb(r['rss_peak_growth_bytes'])} kB); max |θ| {r['max_abs_theta']:.4g}"
        )
    print(f"wrote {settings.out_dir / RESULTS_NAME} and {settings.table}")
    bad = [k for k in RUNS if not results[k]["memory_flat"]]
    if bad:
        raise SystemExit(
            f"soak failed: resident memory grew by more than "
            f"{settings.memory.max_growth_bytes / 1e6:g} MB in {bad} (or no process ran long "
            "enough after its warm-up to judge it)"
        )
    return results


def console(args: list[str] | None = None) -> None:
    """``python -m experiments.soak``: parse the command line and run both soaks."""
    main(command_line(SoakSettings, "python -m experiments.soak", args))
