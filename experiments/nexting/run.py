"""Nexting's settings, features, one online pass over the log, its errors and its files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import tyro

from experiments.common.files import write_csv
from experiments.paths import CRITTERBOT_LOG, DATA_DIR, read_critterbot_log
from horde.learners.gq import GQLambda
from horde.progress import progress
from horde.provenance import atomic_write_json, run_metadata
from horde.sparse import SparseFeatures

#: Columns of the log that are bookkeeping or the behaviour's choices, not sensors.
NON_SENSORS = ("LocalTime", "PowerSource", "ChargeState", "ErrorFlags", "CycleTime",
               "MonitorState", "a[0]", "a[1]", "a[2]", "ActionMode", "optionIndex")  # fmt: skip


@dataclass
class NextingSettings:
    """A horde of nexting demons learning from the real Critterbot log."""

    log: Path = CRITTERBOT_LOG
    """the Critterbot log (space-separated text with a header line; see its README)"""
    out_dir: Path = DATA_DIR / "nexting"
    """where the tidy data, the results and the metadata are written"""
    gammas: tuple[float, ...] = (0.0, 0.5, 0.8, 0.9, 0.95, 0.98)
    """timescales: γ = 0 predicts the next reading; 1/(1 − γ) steps at 100 Hz"""
    bins: int = 8
    """bins per sensor in each tiling"""
    tilings: int = 2
    """tilings per sensor, offset by a fraction of a bin"""
    raw_values: bool = True
    """also give every demon each sensor's scaled reading as a feature (persistence exactly)"""
    alpha_total: float = 0.3
    """α times the mean squared norm of φ"""
    lam: float = 0.9
    """trace decay λ"""
    passes: int = 1
    """passes over the log; the errors are those of the last pass"""
    window: int = 500
    """steps per error window"""
    trace_sensor: str = "IRDistance0"
    """the sensor whose predictions are kept step by step for the figure"""
    seed: int = 0
    """recorded for the run's metadata; the replay itself draws no random numbers"""

    def __post_init__(self) -> None:
        if not self.gammas or any(not 0.0 <= g < 1.0 for g in self.gammas):
            raise ValueError(
                f"gammas must be a non-empty tuple of values in [0, 1); got {self.gammas}"
            )
        if self.alpha_total <= 0 or not 0 <= self.lam <= 1 or self.window < 1:
            raise ValueError(
                f"alpha_total must be > 0, lam in [0, 1] and window >= 1; got "
                f"{self.alpha_total}, {self.lam}, {self.window}"
            )
        if self.passes < 1:
            raise ValueError(f"passes must be >= 1; got {self.passes}")


def sensor_matrix(frame: pd.DataFrame) -> tuple[list[str], np.ndarray]:
    """Every sensor column that varies, scaled to [0, 1] by its range over the log: (T, m)."""
    names = [c for c in frame.columns if c not in NON_SENSORS]
    values = frame[names].to_numpy(dtype=float)
    low, high = values.min(axis=0), values.max(axis=0)
    varies = high > low
    names = [n for n, v in zip(names, varies, strict=True) if v]
    return names, (values[:, varies] - low[varies]) / (high[varies] - low[varies])


def tile_code(scaled: np.ndarray, bins: int, tilings: int) -> tuple[np.ndarray, int]:
    """Active feature indices of every step, (T, m · tilings + 1), and n_features: tiling k of
    sensor j offsets the bins by k / tilings of a bin; the last index is a bias, always on."""
    if bins < 1 or tilings < 1:
        raise ValueError(f"bins and tilings must be >= 1; got bins={bins}, tilings={tilings}")
    steps, m = scaled.shape
    per_tiling = bins + 1  # an offset tiling needs one more bin to cover [0, 1]
    offsets = np.arange(tilings) / tilings
    cell = np.floor(scaled[:, :, None] * bins + offsets[None, None, :]).astype(np.int64)
    cell = np.clip(cell, 0, per_tiling - 1)
    base = (np.arange(m)[:, None] * tilings + np.arange(tilings)[None, :]) * per_tiling
    indices = (base[None] + cell).reshape(steps, m * tilings)
    n_features = m * tilings * per_tiling + 1
    bias = np.full((steps, 1), n_features - 1, dtype=np.int64)
    return np.concatenate([indices, bias], axis=1), n_features


def ideal_returns(cumulant: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = Σ_k γ^k c_{t+k+1} for every t, backwards, truncated at the end: (T, ...)."""
    g = np.zeros_like(cumulant)
    running = np.zeros(cumulant.shape[1:])
    for t in range(cumulant.shape[0] - 2, -1, -1):
        running = cumulant[t + 1] + gamma * running
        g[t] = running
    return g


def _learn(
    scaled: np.ndarray, gammas: tuple[float, ...], settings: NextingSettings
) -> tuple[np.ndarray, int, int]:
    """Every demon's prediction at every step of the last pass, (T, D); n_features, n_active."""
    active, n_features = tile_code(scaled, settings.bins, settings.tilings)
    steps, m = scaled.shape
    values = np.ones(active.shape)
    if settings.raw_values:
        active = np.concatenate([active, np.broadcast_to(n_features + np.arange(m), (steps, m))], 1)
        values = np.concatenate([values, scaled], axis=1)
        n_features += m
    mean_sq_norm = float((values**2).sum(axis=1).mean())
    gamma_of = np.repeat(gammas, m)  # demon d = (gamma index) · m + sensor
    sensor_of = np.tile(np.arange(m), len(gammas))
    alpha = settings.alpha_total / mean_sq_norm
    # One shared trace per γ (ρ = 1 and one λ: every demon of a γ has the same trace), the
    # grouped kernel: the same arithmetic in the same order as one trace per demon, so the same
    # bits, and about 1.8× faster here.
    groups = np.repeat(np.arange(len(gammas)), m)
    learner = GQLambda(
        m * len(gammas), n_features, alpha=alpha, eta=0.0, lam=settings.lam, trace_groups=groups
    )
    predictions = np.zeros((steps, m * len(gammas)))
    schedule = [t for _ in range(settings.passes) for t in range(steps - 1)]
    for t in progress(schedule, desc="nexting", unit="step"):
        if t == 0:
            learner.e = 0.0  # a new pass: the last step of the log does not lead to the first
        phi_t = SparseFeatures(active[t], values[t], n_features)
        predictions[t] = learner.predict(phi_t)
        phi_tp1 = SparseFeatures(active[t + 1], values[t + 1], n_features)
        learner.update(phi_t, 1.0, scaled[t + 1, sensor_of], 0.0, gamma_of, phi_tp1)
    return predictions, n_features, int(active.shape[1])


def _results(
    scaled: np.ndarray, predictions: np.ndarray, names: list[str], gammas: tuple[float, ...],
    settings: NextingSettings,
) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]]:  # fmt: skip
    """errors.csv (every demon's NRMSE and persistence's per window), trace.csv (one sensor's
    predictions and ideal answers) and the results by γ."""
    steps, m = scaled.shape
    ideal = np.concatenate([ideal_returns(scaled, g) for g in gammas], axis=1)
    persistence = np.concatenate([scaled / (1.0 - g) for g in gammas], axis=1)
    horizon = [int(np.ceil(np.log(1e-3) / np.log(g))) if g > 0 else 1 for g in gammas]
    usable = steps - 1 - max(horizon)
    scale = ideal[:usable].std(axis=0)
    scale[scale == 0] = 1.0

    def nrmse(prediction: np.ndarray, rows: slice) -> np.ndarray:
        return np.sqrt(((prediction[rows] - ideal[rows]) ** 2).mean(axis=0)) / scale

    window = settings.window
    starts = np.arange(0, usable - window + 1, window)
    horde = np.array([nrmse(predictions, slice(s, s + window)) for s in starts]).ravel()
    still = np.array([nrmse(persistence, slice(s, s + window)) for s in starts]).ravel()
    n = m * len(gammas)
    errors = pd.DataFrame({
        "window_start": np.repeat(starts, n), "window_stop": np.repeat(starts + window, n),
        "gamma": np.tile(np.repeat(gammas, m), starts.size),
        "sensor": np.tile(names, len(gammas) * starts.size),
        "nrmse": horde, "nrmse_persistence": still,
    })  # fmt: skip
    j = names.index(settings.trace_sensor)
    trace = pd.DataFrame({"step": np.arange(usable), "sensor": settings.trace_sensor})
    for gi, g in enumerate(gammas):
        trace[f"prediction_gamma_{g:g}"] = predictions[:usable, gi * m + j]
        trace[f"ideal_gamma_{g:g}"] = ideal[:usable, gi * m + j]
    first = errors[errors.window_start == 0]
    half = slice(usable // 2, usable)  # the second half of the log, one long window
    late, late_persistence = nrmse(predictions, half), nrmse(persistence, half)
    by_gamma = {}
    for gi, g in enumerate(gammas):
        demons = slice(gi * m, (gi + 1) * m)
        by_gamma[f"{g:g}"] = {
            "nrmse_median_first_window": float(first[first.gamma == g].nrmse.median()),
            "nrmse_median_second_half": float(np.median(late[demons])),
            "nrmse_q90_second_half": float(np.quantile(late[demons], 0.9)),
            "persistence_nrmse_median_second_half": float(np.median(late_persistence[demons])),
            "fraction_beating_persistence_second_half": float(
                (late[demons] < late_persistence[demons]).mean()
            ),
            "n_demons": int(m),
        }
    return errors, trace, by_gamma


def run(settings: NextingSettings) -> dict[str, Any]:
    """Learn every demon online in one pass over the log; write the data; return the results."""
    gammas = tuple(float(g) for g in settings.gammas)
    frame = read_critterbot_log(settings.log)
    names, scaled = sensor_matrix(frame)
    if settings.trace_sensor not in names:
        raise ValueError(
            f"trace_sensor must be one of the log's sensors {names}; got {settings.trace_sensor!r}"
        )
    predictions, n_features, n_active = _learn(scaled, gammas, settings)
    errors, trace, by_gamma = _results(scaled, predictions, names, gammas, settings)
    steps, m = scaled.shape
    seconds = float((frame["LocalTime"].iloc[-1] - frame["LocalTime"].iloc[0]) / 1000.0)
    results = {
        "nexting": {
            "n_demons": int(m * len(gammas)),
            "n_sensors": int(m),
            "n_timescales": len(gammas),
            "n_features": int(n_features),
            "n_active": n_active,
            "n_steps": int(steps),
            "log_seconds": seconds,
            "window": int(settings.window),
            "by_gamma": by_gamma,
        }
    }
    out = settings.out_dir
    write_csv(out / "errors.csv", errors)
    write_csv(out / "trace.csv", trace)
    atomic_write_json(out / "metadata.json", run_metadata(settings, settings.seed, sensors=names))
    atomic_write_json(out / "results.json", results)
    return results


def console(args: list[str] | None = None) -> None:
    """Run, then print each timescale's median NRMSE (1 = the best constant, 0 = perfect)."""
    settings = tyro.cli(NextingSettings, prog="python -m experiments.nexting", args=args)
    r = run(settings)["nexting"]
    print(f"nexting: {r['n_demons']} demons, {r['n_steps']} steps; wrote {settings.out_dir}")
    for gamma, g in r["by_gamma"].items():
        print(
            f"γ = {gamma}: median NRMSE {g['nrmse_median_first_window']:.3f} in the first window, "
            f"{g['nrmse_median_second_half']:.3f} in the second half (persistence "
            f"{g['persistence_nrmse_median_second_half']:.3f})"
        )
