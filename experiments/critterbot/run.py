"""The Critterbot log (``data/raw/critterbot/``, 100 Hz), per wheel in the horde log format:

* ``time_s`` = (LocalTime − first LocalTime) / 1000, after the header rows (PowerSource < 0);
* ``velocity`` = MotorSpeedN × ``counts_per_s_per_unit`` (assumed, README: about 4 encoder
  clicks per 10 ms cycle), so the simulated wheel's level edges apply;
* ``action`` = ROTATE if MotorCommandN ≠ 0 else STOP; no desired mode (every state has mode 0);
* ``behaviour_probability`` is not recorded: the replay estimates b from the log's own counts of
  (state, previous action, action), since the wandering behaviour holds a command for long.

α is selected on the log's first half (:func:`select_alpha`): the reported numbers are the
prediction over the whole log's last ``window`` rows and the log's stopping times at the visits
of its second half, so no reported time is measured in the rows that choose α.

A demonstration that the pipeline runs on a real robot's data, not a reproduction of Fig. 1:
the robot never stops outright nor is suspended, and a step is 10 ms.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from experiments.common.files import command_line
from experiments.common.selection import selection_record, selection_seeds
from experiments.paths import CRITTERBOT_LOG, RUNS_DIR, read_critterbot_log
from horde.logs import RobotLog, write_log
from horde.logs.replay import DivergedError, ReplaySettings, replay
from horde.provenance import atomic_write_json, run_metadata

#: |prediction − the log's own time| / that time above which the demon is reported as not
#: agreeing with the log (the Fig. 1 agreement)
AGREEMENT = 0.05


@dataclass(frozen=True)
class CritterbotSettings:
    """Replay each wheel of the real Critterbot log through the time-to-stop demon."""

    source: Path = CRITTERBOT_LOG
    """the Critterbot log (space-separated text, header line of column names)"""
    wheels: tuple[int, ...] = (0, 1, 2)
    """the wheels to replay, each as its own log"""
    counts_per_s_per_unit: float = 400.0
    """encoder counts per second per firmware velocity unit (assumed, README: ~4 clicks/10 ms)"""
    alpha_grid: tuple[float, ...] = (0.0002, 0.0005, 0.001, 0.002, 0.005)
    """GQ(λ) α values tried on the log's first half, largest first; the first that stays sane
    on every wheel is used (:func:`select_alpha`)"""
    eta: float = 0.0
    """GQ(λ) η (moot at λ = 1)"""
    lam: float = 1.0
    """GQ(λ) λ (Monte-Carlo average, as in Fig. 1)"""
    window: int = 1000
    """rows (10 ms each) at the end of the log over which the prediction is averaged"""
    seed: int = 0
    """recorded for provenance; the replay is deterministic"""
    out_dir: Path = RUNS_DIR / "critterbot"
    """where the converted logs and results are written"""

    def __post_init__(self) -> None:
        if not self.wheels or any(w not in (0, 1, 2) for w in self.wheels):
            raise ValueError(f"wheels must be a non-empty subset of (0, 1, 2); got {self.wheels}")
        if not (np.isfinite(self.counts_per_s_per_unit) and self.counts_per_s_per_unit > 0):
            raise ValueError(
                f"counts_per_s_per_unit must be finite and > 0; got {self.counts_per_s_per_unit!r}"
            )
        if not self.alpha_grid or not all(np.isfinite(a) and 0 < a < 1 for a in self.alpha_grid):
            raise ValueError(
                f"alpha_grid must be a non-empty tuple of values in (0, 1); got {self.alpha_grid}"
            )
        if self.window < 1:
            raise ValueError(f"window must be a positive int; got {self.window!r}")

    def replay_settings(self, path: Path, alpha: float) -> ReplaySettings:
        return ReplaySettings(
            log=path, alpha=alpha, eta=self.eta, lam=self.lam, trace="importance",
            probabilities="estimate_given_previous", window=self.window,
        )  # fmt: skip


def convert(frame: pd.DataFrame, wheel: int, counts_per_s_per_unit: float) -> RobotLog:
    """One wheel of a Critterbot log (a DataFrame of its columns) in the horde log format."""
    needed = ["LocalTime", "PowerSource", f"MotorCommand{wheel}", f"MotorSpeed{wheel}"]
    missing = [c for c in needed if c not in frame.columns]
    if missing:
        raise ValueError(f"the Critterbot log lacks column(s) {missing}")
    data = frame[frame["PowerSource"] >= 0]
    local = data["LocalTime"].to_numpy(dtype=np.float64)
    return RobotLog(
        time_s=(local - local[0]) / 1000.0,
        velocity=data[f"MotorSpeed{wheel}"].to_numpy(dtype=np.float64) * counts_per_s_per_unit,
        action=(data[f"MotorCommand{wheel}"].to_numpy() != 0).astype(np.int64),
        behaviour_probability=np.full(len(data), np.nan),
        surface=("floor",) * len(data),
        metadata={
            "source": "Critterbot wandering-2010-10-05.crtrlog (RLPark), wheel " + str(wheel),
            "velocity_unit": f"encoder counts per second = MotorSpeed{wheel} x "
            f"{counts_per_s_per_unit:g} (assumed)",
            "action": f"ROTATE iff MotorCommand{wheel} != 0",
            "behaviour_probability": "not recorded",
        },
    )


def first_half(log: RobotLog) -> RobotLog:
    """Rows 0 … ⌊T/2⌋ − 1 of ``log``: the rows no reported stopping time is measured in."""
    n = len(log) // 2
    return RobotLog(
        time_s=log.time_s[:n], velocity=log.velocity[:n], action=log.action[:n],
        behaviour_probability=log.behaviour_probability[:n],
        surface=None if log.surface is None else log.surface[:n], metadata=dict(log.metadata),
    )  # fmt: skip


SELECTION_CRITERION = (
    "the largest alpha of the grid for which, on the first half of every wheel's log (rows 0 to "
    "floor(T/2) - 1), the replay does not diverge (horde.logs.replay's check: Q non-finite or "
    "beyond the half's length in steps) and its mean prediction over the half's last `window` "
    "rows lies in [0, the half's length in steps] (a time to stop is not negative); tried "
    "largest first, stopping at the first that passes on every wheel (wheels in order)"
)


def select_alpha(
    logs: dict[str, RobotLog], settings: CritterbotSettings
) -> tuple[float, list[dict[str, Any]]]:
    """α by :data:`SELECTION_CRITERION` on each log's :func:`first_half`, and every replay tried
    (wheel, α, the half's prediction or why it failed). The smallest α of the grid when none
    passes."""
    tried: list[dict[str, Any]] = []
    for alpha in sorted(settings.alpha_grid, reverse=True):
        passes = True
        for name, log in logs.items():
            half = first_half(log)
            try:
                stretch = replay(half, settings.replay_settings(settings.source, alpha))
                predicted = stretch["stretches"][0]["predicted_steps"]
                sane = predicted is not None and 0.0 <= predicted <= len(half)
                tried.append({"wheel": name, "alpha": alpha, "predicted_steps": predicted,
                              "passes": sane})  # fmt: skip
            except DivergedError:
                sane = False
                tried.append({"wheel": name, "alpha": alpha, "predicted_steps": None,
                              "passes": False, "diverged": True})  # fmt: skip
            if not sane:
                passes = False
                break
        if passes:
            return alpha, tried
    return min(settings.alpha_grid), tried


def main(settings: CritterbotSettings) -> dict[str, Any]:
    """Replay each wheel, write the converted logs and the results, print a summary."""
    started = time.perf_counter()
    frame = read_critterbot_log(settings.source)
    logs = {f"wheel{w}": convert(frame, w, settings.counts_per_s_per_unit) for w in settings.wheels}
    alpha, tried = select_alpha(logs, settings)
    wheels: dict[str, Any] = {}
    for name, log in logs.items():
        path = write_log(settings.out_dir / f"{name}.csv.gz", log)
        whole = replay(log, settings.replay_settings(path, alpha))["stretches"][0]
        r = {
            "predicted_steps": whole["predicted_steps"],
            "empirical_steps": whole["empirical_steps"],
            "visits": whole["empirical_visits"],
            "censored_visits": whole["censored_visits"],
            "segment_start_steps": whole["segment_start_steps"],
            "segment_starts": whole["segment_starts"],
            "median_step_s": round(float(np.median(np.diff(log.time_s))), 4),
            "rows": len(log),
        }
        predicted, empirical = r["predicted_steps"], r["empirical_steps"]
        # within AGREEMENT of the log's own time at the visits
        r["agrees"] = bool(
            predicted is not None
            and empirical is not None
            and abs(predicted / empirical - 1.0) <= AGREEMENT
        )
        wheels[name] = r
    reported = [settings.seed]
    selection = selection_record(
        selection_seeds(1), {"alpha": list(settings.alpha_grid)}, SELECTION_CRITERION,
        {"alpha": alpha},
        fixed={
            "lam": "lambda = 1, a Monte-Carlo average, as in Fig. 1 (not tuned here)",
            "eta": "eta = 0, moot at lambda = 1",
            "counts_per_s_per_unit": "the log's README (about 4 encoder clicks per 10 ms "
            "cycle), assumed",
            "window": "horde.logs.replay's averaging window, 1000 rows = 10 s of the log",
            "probabilities": "estimate_given_previous: the log records no b, and the wandering "
            "behaviour holds a command for many steps",
            "selection_seeds": "the replay is deterministic: seed 1000 only names the "
            "selection run, whose held-out data are the log's first half",
        },
        reported_seeds=reported,
    )  # fmt: skip
    results = {
        "critterbot": {
            "wheels": wheels,
            "alpha": alpha,
            "lam": settings.lam,
            "counts_per_s_per_unit": settings.counts_per_s_per_unit,
            "selection": selection,
            "selection_runs": tried,
            "reported_seeds": reported,
        }
    }
    # no wall time in the metadata: a rebuild reproduces the file
    atomic_write_json(settings.out_dir / "metadata.json", run_metadata(settings, settings.seed))
    atomic_write_json(settings.out_dir / "results.json", results)
    print(f"critterbot: ran in {time.perf_counter() - started:.0f} s; alpha = {alpha:g}, chosen "
          "on the log's first half")  # fmt: skip
    print("wheel     predicted [steps]  log at the visits [steps]  visits (censored)")
    for name, r in wheels.items():
        print(
            f"{name:<8} {r['predicted_steps']!s:>18} {r['empirical_steps']!s:>26} "
            f"{r['visits']:>9} ({r['censored_visits']})"
        )
        if not r["agrees"]:
            print(f"critterbot: {name}'s prediction is not within {AGREEMENT:.0%} of the log's")
    print(f"wrote the converted logs, metadata.json and results.json to {settings.out_dir}")
    return results


def console(args: list[str] | None = None) -> None:
    """``python -m experiments.critterbot``: parse the command line and run."""
    main(command_line(CritterbotSettings, "python -m experiments.critterbot", args))
