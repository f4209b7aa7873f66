"""Nexting's settings, features, one online pass over the log, its errors and its files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from experiments.common.files import write_csv
from experiments.paths import CRITTERBOT_LOG, DATA_DIR, read_critterbot_log
from horde.learners.gq import GQLambda
from horde.progress import progress
from horde.provenance import atomic_write_json, run_metadata
from horde.sparse import SparseFeatures

__all__ = [
    "NextingSettings",
    "ideal_returns",
    "main",
    "run",
    "tile_code",
]

#: Columns of the log that are bookkeeping or the behaviour's choices, not sensors.
NON_SENSORS = (
    "LocalTime",
    "PowerSource",
    "ChargeState",
    "ErrorFlags",
    "CycleTime",
    "MonitorState",
    "a[0]",
    "a[1]",
    "a[2]",
    "ActionMode",
    "optionIndex",
)


@dataclass
class NextingSettings:
    """A horde of nexting demons learning from the real Critterbot log."""

    log: Path = CRITTERBOT_LOG
    """the Critterbot log (space-separated text with a header line; see its README)"""
    out_dir: Path = DATA_DIR / "nexting"
    """where the tidy data, the results and the metadata are written"""
    gammas: tuple[float, ...] = (0.0, 0.5, 0.8, 0.9, 0.95, 0.98)
    """timescales (those of the wheel's many-questions horde): γ = 0 predicts the next reading;
    1/(1 − γ) steps at 100 Hz is 20 ms for 0.5, 0.1 s for 0.9 and 0.5 s for 0.98"""
    bins: int = 8
    """bins per sensor in each tiling"""
    tilings: int = 2
    """tilings per sensor, offset by a fraction of a bin"""
    raw_values: bool = True
    """also give every demon each sensor's scaled reading as a feature (then a demon can
    represent persistence, x_j(t) / (1 − γ), exactly, and learn to improve on it)"""
    alpha_total: float = 0.3
    """α times the mean squared norm of φ: the step size shared over the active features"""
    lam: float = 0.9
    """trace decay λ"""
    passes: int = 1
    """passes over the log; the errors are those of the last pass (1: a robot's one life)"""
    window: int = 500
    """steps per error window"""
    trace_sensor: str = "IRDistance0"
    """the sensor whose predictions are kept step by step for the figure"""
    seed: int = 0
    """recorded for the run's metadata; the replay itself draws no random numbers"""


def sensor_matrix(frame: pd.DataFrame) -> tuple[list[str], np.ndarray]:
    """Every sensor column that varies, scaled to [0, 1] by its range over the log: (T, m)."""
    names = [c for c in frame.columns if c not in NON_SENSORS]
    values = frame[names].to_numpy(dtype=float)
    low, high = values.min(axis=0), values.max(axis=0)
    varies = high > low
    names = [n for n, v in zip(names, varies, strict=True) if v]
    scaled = (values[:, varies] - low[varies]) / (high[varies] - low[varies])
    return names, scaled


def tile_code(scaled: np.ndarray, bins: int, tilings: int) -> tuple[np.ndarray, int]:
    """Active feature indices of every step: (T, m · tilings + 1) ints, and n_features.

    Tiling k of sensor j offsets the bins by k / tilings of a bin, so the tilings together
    resolve 1 / (bins · tilings) of the range. The last index is a bias feature, always on.
    """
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


def _check(settings: NextingSettings) -> tuple[float, ...]:
    gammas = tuple(float(g) for g in settings.gammas)
    if not gammas or any(not 0.0 <= g < 1.0 for g in gammas):
        raise ValueError(f"gammas must be a non-empty tuple of values in [0, 1); got {gammas}")
    if settings.alpha_total <= 0 or not 0 <= settings.lam <= 1 or settings.window < 1:
        raise ValueError(
            f"alpha_total must be > 0, lam in [0, 1] and window >= 1; got "
            f"{settings.alpha_total}, {settings.lam}, {settings.window}"
        )
    if settings.passes < 1:
        raise ValueError(f"passes must be >= 1; got {settings.passes}")
    return gammas


def _features(scaled: np.ndarray, settings: NextingSettings) -> tuple[np.ndarray, np.ndarray, int]:
    """Every step's active indices, their values and n_features (tiles, bias, raw readings)."""
    active, n_features = tile_code(scaled, settings.bins, settings.tilings)
    steps, m = scaled.shape
    values = np.ones(active.shape)
    if settings.raw_values:
        raw = np.broadcast_to(n_features + np.arange(m), (steps, m))
        active = np.concatenate([active, raw], axis=1)
        values = np.concatenate([values, scaled], axis=1)
        n_features += m
    return active, values, n_features


def _learn(
    scaled: np.ndarray,
    gammas: tuple[float, ...],
    settings: NextingSettings,
) -> tuple[np.ndarray, int, int]:
    """One online pass (or ``passes``): every demon's prediction at every step, (T, D)."""
    active, values, n_features = _features(scaled, settings)
    steps, m = scaled.shape
    mean_sq_norm = float((values**2).sum(axis=1).mean())
    n_demons = m * len(gammas)
    gamma_of = np.repeat(gammas, m)  # demon d = (gamma index) · m + sensor
    sensor_of = np.tile(np.arange(m), len(gammas))
    learner = GQLambda(
        n_demons,
        n_features,
        alpha=settings.alpha_total / mean_sq_norm,
        eta=0.0,
        lam=settings.lam,
    )
    predictions = np.zeros((steps, n_demons))
    schedule = [t for _ in range(settings.passes) for t in range(steps - 1)]
    for t in progress(schedule, desc="nexting", unit="step"):
        if t == 0:
            learner.e[:] = 0.0  # a new pass: the last step of the log does not lead to the first
        phi_t = SparseFeatures(active[t], values[t], n_features)
        predictions[t] = learner.predict(phi_t)
        phi_tp1 = SparseFeatures(active[t + 1], values[t + 1], n_features)
        learner.update(phi_t, 1.0, scaled[t + 1, sensor_of], 0.0, gamma_of, phi_tp1)
    return predictions, n_features, int(active.shape[1])


@dataclass
class _Answers:
    """The predictions, the ideal answers and persistence, (T, D), and the error scale."""

    predictions: np.ndarray
    ideal: np.ndarray
    persistence: np.ndarray
    usable: int
    scale: np.ndarray

    def nrmse(self, prediction: np.ndarray, rows: slice) -> np.ndarray:
        return np.sqrt(((prediction[rows] - self.ideal[rows]) ** 2).mean(axis=0)) / self.scale


def _answers(scaled: np.ndarray, predictions: np.ndarray, gammas: tuple[float, ...]) -> _Answers:
    steps = scaled.shape[0]
    ideal = np.concatenate([ideal_returns(scaled, g) for g in gammas], axis=1)
    # The reference a demon has to beat: "the reading stays as it is", x_j(t) / (1 − γ).
    persistence = np.concatenate([scaled / (1.0 - g) for g in gammas], axis=1)
    horizon = [int(np.ceil(np.log(1e-3) / np.log(g))) if g > 0 else 1 for g in gammas]
    usable = steps - 1 - max(horizon)
    scale = ideal[:usable].std(axis=0)
    scale[scale == 0] = 1.0
    return _Answers(predictions, ideal, persistence, usable, scale)


def _errors(a: _Answers, names: list[str], gammas: tuple[float, ...], window: int) -> pd.DataFrame:
    """errors.csv: every demon's NRMSE and persistence's, per window."""
    m = len(names)
    rows = []
    for start in range(0, a.usable - window + 1, window):
        rows_ = slice(start, start + window)
        nrmse, nrmse_p = a.nrmse(a.predictions, rows_), a.nrmse(a.persistence, rows_)
        for d in range(m * len(gammas)):
            rows.append((start, start + window, gammas[d // m], names[d % m], nrmse[d], nrmse_p[d]))
    columns = ["window_start", "window_stop", "gamma", "sensor", "nrmse", "nrmse_persistence"]
    return pd.DataFrame(rows, columns=columns)


def _trace(a: _Answers, names: list[str], gammas: tuple[float, ...], sensor: str) -> pd.DataFrame:
    """trace.csv: one sensor's predictions and ideal answers, step by step."""
    j, m = names.index(sensor), len(names)
    trace = pd.DataFrame({"step": np.arange(a.usable), "sensor": sensor})
    for gi, g in enumerate(gammas):
        trace[f"prediction_gamma_{g:g}"] = a.predictions[: a.usable, gi * m + j]
        trace[f"ideal_gamma_{g:g}"] = a.ideal[: a.usable, gi * m + j]
    return trace


def _by_gamma(
    a: _Answers, errors: pd.DataFrame, m: int, gammas: tuple[float, ...]
) -> dict[str, Any]:
    first = errors[errors.window_start == 0]
    half = slice(a.usable // 2, a.usable)  # the second half of the log, one long window
    horde_late, persistence_late = a.nrmse(a.predictions, half), a.nrmse(a.persistence, half)
    by_gamma = {}
    for gi, g in enumerate(gammas):
        demons = slice(gi * m, (gi + 1) * m)
        by_gamma[f"{g:g}"] = {
            "nrmse_median_first_window": float(first[first.gamma == g].nrmse.median()),
            "nrmse_median_second_half": float(np.median(horde_late[demons])),
            "nrmse_q90_second_half": float(np.quantile(horde_late[demons], 0.9)),
            "persistence_nrmse_median_second_half": float(np.median(persistence_late[demons])),
            "fraction_beating_persistence_second_half": float(
                (horde_late[demons] < persistence_late[demons]).mean()
            ),
            "n_demons": int(m),
        }
    return by_gamma


def run(settings: NextingSettings) -> dict[str, Any]:
    """Learn every demon online in one pass over the log; write the data; return the results."""
    gammas = _check(settings)
    frame = read_critterbot_log(settings.log)
    names, scaled = sensor_matrix(frame)
    if settings.trace_sensor not in names:
        raise ValueError(
            f"trace_sensor must be one of the log's sensors {names}; got {settings.trace_sensor!r}"
        )
    predictions, n_features, n_active = _learn(scaled, gammas, settings)
    answers = _answers(scaled, predictions, gammas)
    errors = _errors(answers, names, gammas, settings.window)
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
            "by_gamma": _by_gamma(answers, errors, m, gammas),
        }
    }
    out = settings.out_dir
    write_csv(out / "errors.csv", errors)
    write_csv(out / "trace.csv", _trace(answers, names, gammas, settings.trace_sensor))
    atomic_write_json(out / "metadata.json", run_metadata(settings, settings.seed, sensors=names))
    atomic_write_json(out / "results.json", results)
    return results


FILES = ("errors.csv", "trace.csv", "metadata.json", "results.json")


def main(settings: NextingSettings) -> dict[str, Any]:
    """Run, then print a short table (NRMSE: 1 = the best constant, 0 = perfect) and the files."""
    results = run(settings)
    r = results["nexting"]
    print(
        f"nexting: {r['n_demons']} demons ({r['n_sensors']} sensors x {len(r['by_gamma'])} "
        f"timescales), {r['n_steps']} steps ({r['log_seconds']:.0f} s) of the log"
    )
    print(
        f"{'gamma':>6} {'NRMSE first window':>19} {'NRMSE 2nd half':>15} "
        f"{'persistence':>12} {'beat persistence':>17}"
    )
    for gamma, g in r["by_gamma"].items():
        print(
            f"{gamma:>6} {g['nrmse_median_first_window']:>19.3f} "
            f"{g['nrmse_median_second_half']:>15.3f} "
            f"{g['persistence_nrmse_median_second_half']:>12.3f} "
            f"{100 * g['fraction_beating_persistence_second_half']:>16.0f}%"
        )
    print("(median over sensors; NRMSE 1 = the best constant prediction, 0 = perfect)")
    print("wrote " + ", ".join(str(settings.out_dir / f) for f in FILES))
    return results
