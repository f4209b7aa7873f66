r"""Robot logs: a documented CSV format, the time-to-stop demon learnt from one, and the
empirical stopping times measured from the log's own STOP segments.

A user with a real robot runs the same demon over their own log (``python -m horde.replay
LOG.csv``, see :mod:`horde.replay`); the simulator writes its runs in the same format.

The log format (version 1)
--------------------------
A CSV file (optionally gzip-compressed, ``.csv.gz``), one row per control step, in time order.
Lines that start with ``#`` before the header are comments (``# key: value`` metadata, e.g. the
unit of ``velocity`` or the surface); then one header line names the columns, and each line
after it is one step, with one field per column (blank lines may only end the file). Errors
name the file's own 1-based line, comments and header included. Columns, in any order:

=========================  ========  ===========================================================
column                     required  meaning
=========================  ========  ===========================================================
``time_s``                 yes       time of the step [s], strictly increasing
``velocity``               yes       the wheel velocity measured over the control period that
                                     ends at this step, in encoder counts per second (signed;
                                     other units: rescale, see ``edges``); a reading of 0 means
                                     the wheel is seen to stand still
``action``                 yes       the command sent at this step: 0 = STOP, 1 = ROTATE
``behaviour_probability``  no        b(a_t|s_t), the probability with which the behaviour chose
                                     ``action``, in (0, 1]; empty where unknown
``desired_mode``           no        the environment's desired mode m_t: 0 = STOP, 1 = ROTATE;
                                     without it every step has mode 0
``surface``                no        a label for the floor (``wood``, ...), used to report each
                                     stretch of the log separately
=========================  ========  ===========================================================

Other columns are allowed and ignored (the simulator adds ρ, δ, the curiosity reward and the
demon's prediction).

What the demon learns from it
-----------------------------
Row t gives the state s_t = 2 · level(velocity_t) + m_t (the seed's 16-bit state), the action
a_t and b(a_t|s_t); row t + 1 gives the next reading and s_{t+1}. The demon answers
q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0}, π = STOP⟩ with GQ(λ)
(:class:`horde.stopping.StoppingDemons`), so a log of T rows gives T − 1 updates. Where b
is unknown it is estimated from the log's own counts, b̂(a|s) = (n(s, a) + 1) / (n(s) + 2)
(Laplace's rule; see :func:`estimate_behaviour_probabilities`): ρ is then only as good as
that estimate.

Empirical stopping times from the log
-------------------------------------
For every step t at which STOP was sent, the log itself says how long the wheel took to stop if
STOP was then held: the k ≥ 1 with a_t = … = a_{t+k−1} = STOP and the first zero reading at
t + k (:func:`stopping_steps`). A STOP run that is broken by ROTATE, or by the end of the log,
before a zero reading is *censored* and gives no time. Averaged over every STOP step in state s
this is the every-visit Monte-Carlo estimate of Q(s, STOP), which is what a λ = 1 demon learns;
averaged over the first step of each STOP segment only, it is the stopping time from the
situation in which the STOP command began (:func:`empirical_stopping_times`).
"""

from __future__ import annotations

import csv
import gzip
import io
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NoReturn

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from horde._textlog import (
    LogFormatError,
    TextTable,
    check_column_names,
    check_field_count,
    parse_numbers,
    read_nonblank_lines,
)
from horde.progress import progress
from horde.provenance import atomic_write
from horde.robot.encoding import N_SEED_STATES, STOP
from horde.robot.stopping import StoppingDemons
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S

__all__ = [
    "FORMAT_VERSION",
    "OPTIONAL_COLUMNS",
    "REQUIRED_COLUMNS",
    "LogFormatError",
    "ReplayResult",
    "RobotLog",
    "StoppingTimes",
    "empirical_stopping_times",
    "estimate_behaviour_probabilities",
    "learn_stopping_demon",
    "read_log",
    "seed_states",
    "stopping_steps",
    "velocity_levels",
    "write_log",
]

FORMAT_VERSION = 1
ROTATE = 1
REQUIRED_COLUMNS = ("time_s", "velocity", "action")
OPTIONAL_COLUMNS = ("behaviour_probability", "desired_mode", "surface")

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
ProbabilitySource = Literal["auto", "log", "estimate", "estimate_given_previous"]
PROBABILITY_SOURCES = ("auto", "log", "estimate", "estimate_given_previous")


def _first_bad(mask: NDArray[np.bool_]) -> int:
    return int(np.flatnonzero(mask)[0])


def _fail_at_row(i: int, column: str, problem: str) -> NoReturn:
    raise ValueError(f"row {i} (0-based), column {column!r}: {problem}")


def _check_steps(
    time_s: FloatArray,
    velocity: FloatArray,
    action: NDArray[Any],
    behaviour_probability: FloatArray,
    desired_mode: NDArray[Any] | None,
    fail: Callable[[int, str, str], NoReturn] = _fail_at_row,
) -> None:
    """The checks every log passes; ``fail(i, column, problem)`` raises for row i."""
    for name, reals in (("time_s", time_s), ("velocity", velocity)):
        finite = np.isfinite(reals)
        if not finite.all():
            i = _first_bad(~finite)
            fail(i, name, f"{float(reals[i])!r} is not a finite number")
    backwards = np.diff(time_s) <= 0
    if backwards.any():
        i = _first_bad(backwards) + 1
        fail(
            i,
            "time_s",
            f"time goes backwards or stands still: {float(time_s[i])!r} after "
            f"{float(time_s[i - 1])!r} (time_s must be strictly increasing)",
        )
    codes: list[tuple[str, NDArray[Any] | None, str]] = [
        ("action", action, "an action (0 = STOP, 1 = ROTATE)"),
        ("desired_mode", desired_mode, "a desired mode (0 = STOP, 1 = ROTATE)"),
    ]
    for name, values, meaning in codes:
        if values is None:
            continue
        bad = (values != STOP) & (values != ROTATE)
        if values.dtype.kind not in "iu" and not bad.any():
            raise ValueError(f"{name} must be an integer array of 0s and 1s; got {values.dtype}")
        if bad.any():
            i = _first_bad(bad)
            fail(i, name, f"{values[i].item()!r} is not {meaning}")
    b = behaviour_probability
    bad_b = ~np.isnan(b) & ~((b > 0) & (b <= 1))
    if bad_b.any():
        i = _first_bad(bad_b)
        fail(
            i,
            "behaviour_probability",
            f"{float(b[i])!r} is not a probability in (0, 1] (leave it empty where unknown)",
        )


@dataclass(frozen=True)
class RobotLog:
    """One robot's log, validated: every array has shape (T,), T ≥ 2.

    ``behaviour_probability`` is NaN where unknown; ``desired_mode`` is None when the log has
    no desired mode; ``surface`` is None when it has no surface labels. A bad value raises a
    ``ValueError`` naming its row (0-based) and column; :func:`read_log` names file lines.
    """

    time_s: FloatArray
    velocity: FloatArray
    action: IntArray
    behaviour_probability: FloatArray
    desired_mode: IntArray | None = None
    surface: tuple[str, ...] | None = None
    metadata: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = np.shape(self.time_s)[0] if np.ndim(self.time_s) == 1 else -1
        if n < 2:
            raise ValueError(
                f"time_s must be a 1-D array of at least 2 steps; got shape {np.shape(self.time_s)}"
            )
        arrays: dict[str, Any] = {
            "velocity": self.velocity,
            "action": self.action,
            "behaviour_probability": self.behaviour_probability,
        }
        if self.desired_mode is not None:
            arrays["desired_mode"] = self.desired_mode
        for name, arr in arrays.items():
            if np.shape(arr) != (n,):
                raise ValueError(f"{name} must have shape ({n},) like time_s; got {np.shape(arr)}")
        if self.surface is not None and len(self.surface) != n:
            raise ValueError(f"surface must have {n} labels like time_s; got {len(self.surface)}")
        _check_steps(
            np.asarray(self.time_s, dtype=np.float64),
            np.asarray(self.velocity, dtype=np.float64),
            np.asarray(self.action),
            np.asarray(self.behaviour_probability, dtype=np.float64),
            None if self.desired_mode is None else np.asarray(self.desired_mode),
        )

    def __len__(self) -> int:
        return int(np.shape(self.time_s)[0])

    @property
    def has_probabilities(self) -> bool:
        """True if every row's b(a_t|s_t) is known."""
        return bool(np.all(~np.isnan(self.behaviour_probability)))


def read_log(path: Path | str) -> RobotLog:
    """Read and validate a log (see the module docstring for the format).

    Every line of the file counts in the messages: comment lines, the header and data rows
    (line 1 is the file's first line).

    Raises:
        FileNotFoundError: no file at ``path``.
        IsADirectoryError: ``path`` is a directory.
        LogFormatError: (a ``ValueError``) anything malformed, named as ``"{path}, line L,
            column C 'name': problem"``: an empty or header-only file, a missing or repeated
            column, a line with too many or too few fields, a blank or unparsable value, time
            that goes backwards, an action or desired mode other than 0/1, a probability
            outside (0, 1], a ``.gz`` file that is not gzip or is cut short, text that is not
            UTF-8.
    """
    path = Path(path)
    lines = read_nonblank_lines(path, f" {list(REQUIRED_COLUMNS)}")
    n_comments = 0
    while n_comments < len(lines) and lines[n_comments].startswith("#"):
        n_comments += 1
    if n_comments == len(lines):
        raise LogFormatError(
            path,
            n_comments + 1,
            "no header after the comment lines; expected a line naming the columns "
            f"{list(REQUIRED_COLUMNS)}",
        )
    table = _read_table(path, lines[n_comments:], header_line=n_comments + 1)
    return _log_from_table(table, _metadata(lines[:n_comments]))


def _metadata(comments: list[str]) -> dict[str, str]:
    """The ``# key: value`` pairs of the comment lines (a comment without a colon is prose)."""
    metadata: dict[str, str] = {}
    for comment in comments:
        key, sep, value = comment[1:].partition(":")
        if sep:
            metadata[key.strip()] = value.strip()
    return metadata


def _read_table(path: Path, lines: list[str], header_line: int) -> TextTable:
    """The CSV header (on file line ``header_line``, the first of ``lines``) and the steps
    after it, checked: named, distinct and complete columns, one field per column, T ≥ 2."""
    reader = csv.reader(lines, strict=True)
    rows: list[list[str]] = []
    row_lines: list[int] = []
    start = 0  # lines of the header and rows read so far
    try:
        header = [name.strip() for name in next(reader)]
        _check_header(path, header_line, header)
        start = reader.line_num
        for fields in reader:
            line = header_line + start
            start = reader.line_num
            check_field_count(path, line, fields, header, f"the header (line {header_line})")
            rows.append(fields)
            row_lines.append(line)
    except csv.Error as error:
        raise LogFormatError(path, header_line + start, f"bad CSV: {error}") from None
    if len(rows) < 2:
        problem = (
            "the header names the columns but no step follows"
            if not rows
            else "a log needs at least 2 steps (T rows give T − 1 updates); this one has 1"
        )
        raise LogFormatError(path, header_line + len(rows), problem)
    return TextTable(path, header, rows, row_lines)


def _check_header(path: Path, header_line: int, header: list[str]) -> None:
    """Named, distinct columns, among them every required one."""
    check_column_names(path, header_line, header)
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise LogFormatError(
            path,
            header_line,
            f"the header lacks the required column(s) {missing}; it names {header}; "
            f"required: {list(REQUIRED_COLUMNS)}, optional: {list(OPTIONAL_COLUMNS)}",
        )


def _log_from_table(table: TextTable, metadata: dict[str, str]) -> RobotLog:
    """The columns of ``table`` parsed and checked (each error names its file line)."""
    time_s = table.numbers("time_s")
    velocity = table.numbers("velocity")
    action = _parse_codes(table, "action", "an action (0 = STOP, 1 = ROTATE)")
    prob = _parse_probabilities(table)
    mode = None
    if "desired_mode" in table.header:
        mode = _parse_codes(table, "desired_mode", "a desired mode (0 = STOP, 1 = ROTATE)")
    _check_steps(time_s, velocity, action, prob, mode, table.fail)
    surface = tuple(table.texts("surface")) if "surface" in table.header else None
    return RobotLog(
        time_s=time_s,
        velocity=velocity,
        action=action,
        behaviour_probability=prob,
        desired_mode=mode,
        surface=surface,
        metadata=metadata,
    )


def _parse_codes(table: TextTable, name: str, meaning: str) -> IntArray:
    """A column of 0/1 codes (``1`` or ``1.0``) as int64; anything else names its line."""
    numbers = table.numbers(name, meaning)
    whole = numbers % 1 == 0
    if not whole.all():
        i = _first_bad(~whole)
        table.fail(i, name, f"{table.field(i, name)!r} is not {meaning}")
    return numbers.astype(np.int64)


def _parse_probabilities(table: TextTable) -> FloatArray:
    """The ``behaviour_probability`` column, NaN where empty (or everywhere without it)."""
    prob = np.full(len(table.rows), np.nan)
    if "behaviour_probability" in table.header:
        values = table.texts("behaviour_probability")
        known = [i for i, v in enumerate(values) if v.strip()]
        prob[known] = parse_numbers(
            table.path,
            [values[i] for i in known],
            [table.lines[i] for i in known],
            table.label("behaviour_probability"),
            "a probability in (0, 1] or empty",
        )
    return prob


def write_log(
    path: Path | str,
    log: RobotLog,
    extra_columns: Mapping[str, ArrayLike] | None = None,
    metadata: Mapping[str, object] | None = None,
) -> Path:
    """Write ``log`` (and any ``extra_columns``, one value per row) atomically.

    Floats are written with ``repr`` precision, so :func:`read_log` gives back the same
    numbers bit for bit. A ``.gz`` suffix compresses the file.
    """
    path = Path(path)
    columns: dict[str, Any] = {
        "time_s": log.time_s,
        "velocity": log.velocity,
        "action": log.action,
        "behaviour_probability": log.behaviour_probability,
    }
    if log.desired_mode is not None:
        columns["desired_mode"] = log.desired_mode
    if log.surface is not None:
        columns["surface"] = list(log.surface)
    for name, values in (extra_columns or {}).items():
        if name in columns:
            raise ValueError(f"extra column {name!r} clashes with a log column")
        if np.shape(values) != (len(log),):
            raise ValueError(f"extra column {name!r} must have shape ({len(log)},); got "
                             f"{np.shape(values)}")  # fmt: skip
        columns[name] = values
    frame = pd.DataFrame(columns)
    header = {"format": f"horde robot log v{FORMAT_VERSION}", **log.metadata, **(metadata or {})}
    lines = "".join(f"# {k}: {str(v).replace(chr(10), ' ')}\n" for k, v in header.items())

    def write(tmp: Path) -> None:
        if path.suffix != ".gz":
            with open(tmp, "w", encoding="utf-8", newline="") as handle:
                handle.write(lines)
                frame.to_csv(handle, index=False, na_rep="")
            return
        # mtime = 0 and no file name in the gzip header: the same log gives the same bytes
        with (
            open(tmp, "wb") as raw,
            gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as packed,
            io.TextIOWrapper(packed, encoding="utf-8", newline="") as handle,
        ):
            handle.write(lines)
            frame.to_csv(handle, index=False, na_rep="")

    return atomic_write(path, write)


def velocity_levels(
    velocity: ArrayLike,
    edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S,
    stopped_below: float = 0.0,
) -> IntArray:
    """The seed's velocity level 0..7 of each reading.

    Level 0 iff |velocity| ≤ ``stopped_below`` (the wheel is seen to stand still); otherwise
    1 + the number of ``edges`` (increasing, in the log's velocity unit; default the simulated
    wheel's, in counts/s) that |velocity| reaches. With the defaults this equals
    :func:`horde.wheel.velocity_level` of the simulator's readings.
    """
    e = np.asarray(edges, dtype=np.float64)
    if e.shape != (len(LEVEL_EDGES_COUNTS_PER_S),) or np.any(np.diff(e) <= 0) or e[0] <= 0:
        raise ValueError(
            f"edges must be {len(LEVEL_EDGES_COUNTS_PER_S)} positive increasing speeds; got {e}"
        )
    if not (math.isfinite(stopped_below) and 0.0 <= stopped_below < e[0]):
        raise ValueError(
            f"stopped_below must be in [0, {e[0]:g}) (below the first edge); got {stopped_below!r}"
        )
    speed = np.abs(np.asarray(velocity, dtype=np.float64))
    level = 1 + np.searchsorted(e, speed, side="right")
    return np.where(speed <= stopped_below, 0, level).astype(np.int64)


def seed_states(
    log: RobotLog, edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S, stopped_below: float = 0.0
) -> IntArray:
    """s_t = 2 · level(velocity_t) + m_t for every row (m_t = 0 without a desired mode)."""
    level = velocity_levels(log.velocity, edges, stopped_below)
    mode = np.zeros_like(level) if log.desired_mode is None else log.desired_mode
    return 2 * level + np.asarray(mode, dtype=np.int64)


def estimate_behaviour_probabilities(
    states: ArrayLike,
    actions: ArrayLike,
    n_states: int = N_SEED_STATES,
    prior: float = 1.0,
    given_previous_action: bool = False,
) -> FloatArray:
    """b̂(a_t|s_t) for every row from the log's counts: (n(s, a) + prior) / (n(s) + 2 · prior).

    The counts are over the whole log (an offline estimate of a stationary behaviour); with
    ``prior`` = 1 this is Laplace's rule, which keeps every estimate in (0, 1). With
    ``given_previous_action`` the counts are also split by a_{t−1} (none at t = 0): the right
    model of a behaviour that holds a command for many steps, whose b(STOP|s) is near 1 once
    it has begun to stop and near 0 before, where the plain counts would give a ρ that grows
    without bound over a STOP run.
    """
    s = np.asarray(states, dtype=np.int64)
    a = np.asarray(actions, dtype=np.int64)
    if s.shape != a.shape or s.ndim != 1:
        raise ValueError(f"states and actions must be 1-D of one shape; got {s.shape}, {a.shape}")
    if not (math.isfinite(prior) and prior > 0):
        raise ValueError(f"prior must be finite and > 0; got {prior!r}")
    context = s
    n_context = n_states
    if given_previous_action:
        previous = np.concatenate([[2], a[:-1]])  # 2: no previous action
        context = 3 * s + previous
        n_context = 3 * n_states
    counts = np.zeros((n_context, 2))
    np.add.at(counts, (context, a), 1.0)
    b_hat = (counts + prior) / (counts.sum(axis=1, keepdims=True) + 2.0 * prior)
    return np.asarray(b_hat[context, a], dtype=np.float64)


@dataclass(frozen=True)
class ReplayResult:
    """What the demon learnt from a log of T rows (T − 1 updates)."""

    states: IntArray
    """s_t for every row, (T,)"""
    stop_values: FloatArray
    """Q(s, STOP) for all 16 states after the update of step t, (T − 1, 16)"""
    delta: FloatArray
    """δ_t, (T − 1,)"""
    rho: FloatArray
    """ρ_t = π(a_t|s_t) / b(a_t|s_t), (T − 1,)"""
    behaviour_probability: FloatArray
    """the b(a_t|s_t) used, (T − 1,)"""
    probability_source: str
    """``log`` (the log's own column) or ``estimate`` (from counts)"""


def learn_stopping_demon(
    log: RobotLog,
    alpha: float,
    eta: float,
    lam: float,
    *,
    probabilities: ProbabilitySource = "auto",
    edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S,
    stopped_below: float = 0.0,
) -> ReplayResult:
    """Run the seed's time-to-stop demon (GQ(λ), value function initially 0) over ``log``.

    Args:
        log: the robot's log.
        alpha, eta, lam: GQ(λ)'s α, η and λ.
        probabilities: where b(a_t|s_t) comes from: ``log`` (the column; every row must have
            one), ``estimate`` (:func:`estimate_behaviour_probabilities`),
            ``estimate_given_previous`` (the same, split by the previous action), or ``auto``
            (the log's if every row has one, else ``estimate``).
        edges, stopped_below: the velocity levels (see :func:`velocity_levels`).
    """
    if probabilities not in PROBABILITY_SOURCES:
        raise ValueError(
            f"probabilities must be one of {PROBABILITY_SOURCES}; got {probabilities!r}"
        )
    states = seed_states(log, edges, stopped_below)
    stopped = velocity_levels(log.velocity, edges, stopped_below) == 0
    source = probabilities
    if source == "auto":
        source = "log" if log.has_probabilities else "estimate"
    if source == "log":
        if not log.has_probabilities:
            i = _first_bad(np.isnan(log.behaviour_probability))
            raise ValueError(
                f"probabilities='log' needs behaviour_probability on every row; row {i} has none "
                "(use probabilities='estimate')"
            )
        b = np.asarray(log.behaviour_probability, dtype=np.float64)
    else:
        b = estimate_behaviour_probabilities(
            states, log.action, given_previous_action=source == "estimate_given_previous"
        )
    demon = StoppingDemons(1, alpha, eta, lam)
    n = len(log) - 1
    stop_values = np.empty((n, N_SEED_STATES))
    delta = np.empty(n)
    action = np.asarray(log.action, dtype=np.int64)
    reading = (~stopped).astype(np.int64)  # γ_{t+1} = 1{reading_{t+1} ≠ 0}
    for t in progress(range(n), desc="replay", unit="step", leave=False):
        delta[t] = demon.update(
            states[t : t + 1], action[t : t + 1], b[t : t + 1], reading[t + 1 : t + 2],
            states[t + 1 : t + 2],
        )[0]  # fmt: skip
        stop_values[t] = demon.stop_values()[0]
    rho = (action[:n] == STOP) / b[:n]
    return ReplayResult(states, stop_values, delta, rho, b[:n].copy(), source)


def stopping_steps(
    log: RobotLog, edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S, stopped_below: float = 0.0
) -> FloatArray:
    """For every row t: the k ≥ 1 steps to the first zero reading while STOP is held from t.

    NaN where a_t is not STOP or the STOP run is censored (ROTATE, or the log's end, comes
    before a zero reading). Shape (T,).
    """
    stopped = velocity_levels(log.velocity, edges, stopped_below) == 0
    action = np.asarray(log.action)
    k = np.full(len(log), np.nan)
    for t in range(len(log) - 2, -1, -1):
        if action[t] != STOP:
            continue
        if stopped[t + 1]:
            k[t] = 1.0
        elif not np.isnan(k[t + 1]):  # a_{t+1} = STOP and its run reaches a zero reading
            k[t] = 1.0 + k[t + 1]
    return k


@dataclass(frozen=True)
class StoppingTimes:
    """Empirical stopping times in one state, measured from a log."""

    state: int
    every_visit_mean: float
    """mean k over every uncensored STOP step in the state (NaN if none): what λ = 1 learns"""
    every_visit_n: int
    censored_n: int
    """STOP steps in the state whose run was censored"""
    segment_start_mean: float
    """mean k over the first steps of STOP segments that begin in the state (NaN if none)"""
    segment_start_n: int


def empirical_stopping_times(
    log: RobotLog,
    rows: slice | NDArray[np.bool_] | None = None,
    edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S,
    stopped_below: float = 0.0,
) -> list[StoppingTimes]:
    """Every state's empirical stopping time from the log's STOP segments (16 entries).

    ``rows`` restricts the visits counted (e.g. the last half of one surface's stretch); the
    runs may continue past it.
    """
    k = stopping_steps(log, edges, stopped_below)
    states = seed_states(log, edges, stopped_below)
    action = np.asarray(log.action)
    start = (action == STOP) & np.concatenate([[True], action[:-1] != STOP])
    keep = np.ones(len(log), dtype=bool)
    if rows is not None:
        keep = np.zeros(len(log), dtype=bool)
        keep[rows] = True
    out = []
    for s in range(N_SEED_STATES):
        visit = keep & (states == s) & (action == STOP)
        done = visit & ~np.isnan(k)
        first = done & start
        out.append(
            StoppingTimes(
                state=s,
                every_visit_mean=float(k[done].mean()) if done.any() else math.nan,
                every_visit_n=int(done.sum()),
                censored_n=int((visit & np.isnan(k)).sum()),
                segment_start_mean=float(k[first].mean()) if first.any() else math.nan,
                segment_start_n=int(first.sum()),
            )
        )
    return out
