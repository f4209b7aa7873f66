"""Stream checkpoints: a stream stopped at step k (an exception, or SIGKILL) and run again
resumes from its last checkpoint to the results of a run never stopped, bit for bit."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import horde.checkpoint
from experiments.common.stream import (
    DemonSettings,
    DivergenceGuard,
    Phase,
    StreamCheckpoint,
    StreamObserver,
    StreamRecord,
    StreamStep,
    WheelSettings,
    record_stream,
    run_stream,
)
from experiments.curiosity.rewards import IntrospectiveCuriosity, IntrospectiveDemon
from experiments.curiosity.run import Distractors
from experiments.stopping_curve.behaviour import RandomBursts
from horde.learners.gq import GQLambda
from horde.robot.behaviours import (
    Alternation,
    Behaviour,
    CuriosityQLearning,
    GradientBandit,
    TaskQLearning,
    UniformRandom,
)

PHASES = [Phase("wood", 120), Phase("suspended", 80)]
DEMON = DemonSettings(alpha=0.1, eta=0.01, lam=0.9)
NOISY = WheelSettings(encoder_noise=0.02)  # the wheel's generator draws at every step


class Interrupt(Exception):
    """The outage an observer simulates."""


class StopAt(StreamObserver):
    """Raises before step ``stop_at`` is recorded (None: never); keeps no state. Both are
    private, so a run that stops and the run that resumes have the same settings."""

    def __init__(self, stop_at: int | None = None, sleep_s: float = 0.0) -> None:
        self._stop_at, self._sleep_s = stop_at, sleep_s

    def on_step(self, step: StreamStep) -> None:
        if step.t == self._stop_at:
            raise Interrupt(f"stopped at step {step.t}")
        if self._sleep_s:
            time.sleep(self._sleep_s)

    def get_state(self) -> dict[str, Any]:
        return {}

    def set_state(self, state: dict[str, Any]) -> None:
        return None


def _bandit() -> Behaviour:
    arms = [TaskQLearning(epsilon=0.1), UniformRandom(), Alternation(5), Alternation(1)]
    return GradientBandit(arms, block_steps=10, step_size=0.5)


# each case exercises other state: Q, the bandit's preferences, arms and generator, the
# wheel's noise generator, the distractors' learner and generator, the divergence guard
CASES = {
    "task": (lambda: TaskQLearning(epsilon=0.1), {}),
    "bandit": (_bandit, {"wheel": NOISY}),
    "curiosity+distractors+guard": (
        lambda: CuriosityQLearning(weight=0.5, curiosity_scale=0.1),
        {"sources": True, "guard": 2.0, "wheel": NOISY},
    ),
    # an introspective reward: its statistics, its Autostep distractors and their generator
    "introspective+distractors": (
        lambda: CuriosityQLearning(weight=0.5, curiosity_scale=1.0),
        {"introspective": "unexpected_demon_error"},
    ),
}


def _stream(case: str, observers: list[StreamObserver], **kwargs: Any) -> dict[str, Any]:
    """Run a case; return everything it recorded and every final weight."""
    make_behaviour, extra = CASES[case]
    sources = [Distractors(2, DEMON)] if extra.get("sources") else []
    guard = DivergenceGuard(extra["guard"]) if "guard" in extra else None
    if "introspective" in extra:
        kwargs["curiosity_reward"] = IntrospectiveCuriosity(
            extra["introspective"], 2, IntrospectiveDemon(), DEMON.eta
        )
    rec = record_stream(
        make_behaviour(),
        PHASES,
        3,
        11,
        DEMON,
        extra.get("wheel", WheelSettings()),
        curiosity_sources=sources,
        divergence=guard,
        observers=observers,
        **kwargs,
    )
    out = _arrays(rec)
    out["theta"] = rec.stop_values[-1]  # Q(s, STOP) after the last step, every robot
    if sources:
        assert sources[0].learner is not None
        out["distractor_theta"] = sources[0].learner.theta.copy()
    if guard is not None:
        out["diverged_at"] = guard.diverged_at.copy()
    return out


def _arrays(rec: StreamRecord) -> dict[str, Any]:
    out: dict[str, Any] = {f.name: getattr(rec, f.name) for f in dataclasses.fields(rec)}
    out["arm_probabilities"] = np.array(rec.arm_probabilities)
    out["surface"] = np.array(rec.surface)
    return out


def _assert_identical(got: dict[str, Any], want: dict[str, Any]) -> None:
    assert got.keys() == want.keys()
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name, strict=True)


@pytest.mark.parametrize("case", list(CASES))
# the last save before the stop is in the first phase (50), in the second (125), or at the
# start of the second (120: the first phase is over, and must not be entered again)
@pytest.mark.parametrize(("stop_at", "every"), [(63, 25), (137, 25), (130, 40)])
def test_a_stream_stopped_at_step_k_resumes_bit_for_bit(
    tmp_path: Path, case: str, stop_at: int, every: int
) -> None:
    straight = _stream(case, [StopAt()])
    checkpoint = StreamCheckpoint(tmp_path / "stream.npz", every=every)
    with pytest.raises(Interrupt):
        _stream(case, [StopAt(stop_at)], checkpoint=checkpoint)
    assert checkpoint.path.exists()
    resumed = _stream(case, [StopAt()], checkpoint=checkpoint)
    _assert_identical(resumed, straight)
    assert not checkpoint.path.exists()  # a finished run leaves no checkpoint behind
    assert not list(tmp_path.iterdir())  # nor a temporary file


def test_checkpointing_is_off_by_default_and_changes_nothing(tmp_path: Path) -> None:
    plain = _stream("bandit", [StopAt()])
    saved = _stream("bandit", [StopAt()], checkpoint=StreamCheckpoint(tmp_path / "c.npz", 7))
    _assert_identical(saved, plain)


def _checkpoint_at_step_50(tmp_path: Path) -> StreamCheckpoint:
    checkpoint = StreamCheckpoint(tmp_path / "stream.npz", every=50)
    with pytest.raises(Interrupt):
        _stream("task", [StopAt(70)], checkpoint=checkpoint)
    return checkpoint


def test_a_corrupt_or_truncated_checkpoint_is_refused_naming_the_file(tmp_path: Path) -> None:
    checkpoint = _checkpoint_at_step_50(tmp_path)
    whole = checkpoint.path.read_bytes()
    step = '"t": 50'.encode("utf-32-le")  # the header's next step (numpy text is UTF-32)
    assert whole.count(step) == 1
    flipped = bytearray(whole)
    flipped[len(whole) // 2] ^= 0xFF  # one byte of an array
    for broken in (
        whole[: len(whole) // 2],
        whole[:-1],
        b"",
        bytes(flipped),
        whole.replace(step, '"t": 40'.encode("utf-32-le")),
    ):
        checkpoint.path.write_bytes(broken)
        with pytest.raises(
            ValueError,
            match=r"stream\.npz: (not a readable|truncated or corrupt|corrupt)",
        ):
            _stream("task", [StopAt()], checkpoint=checkpoint)
    # a member changed and the zip rewritten whole (its CRCs right): only the checksum sees it
    checkpoint.path.write_bytes(whole)
    with np.load(checkpoint.path, allow_pickle=False) as archive:
        members = {name: archive[name] for name in archive.files}
    members["behaviour/q"] = members["behaviour/q"] + 1e-12
    with open(checkpoint.path, "wb") as f:
        np.savez(f, **members)
    with pytest.raises(ValueError, match=r"stream\.npz: corrupt checkpoint \(its SHA-256"):
        _stream("task", [StopAt()], checkpoint=checkpoint)
    members["pickled"] = np.array([{"a": 1}], dtype=object)
    with open(checkpoint.path, "wb") as f:
        np.savez(f, **members)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"stream\.npz: .*pickle"):
        _stream("task", [StopAt()], checkpoint=checkpoint)


def test_a_checkpoint_of_other_settings_is_refused_naming_what_differs(tmp_path: Path) -> None:
    checkpoint = _checkpoint_at_step_50(tmp_path)
    same: dict[str, Any] = {"observers": [StopAt()], "checkpoint": checkpoint}
    with pytest.raises(
        ValueError,
        match=r"stream\.npz: .*other settings \(seed: 11 in the "
        r"file, 12 here\)",
    ):
        record_stream(TaskQLearning(epsilon=0.1), PHASES, 3, 12, DEMON, **same)
    with pytest.raises(
        ValueError,
        match=r"stream\.npz: .*behaviour\.epsilon: 0\.1 in the file, "
        r"0\.2 here",
    ):
        record_stream(TaskQLearning(epsilon=0.2), PHASES, 3, 11, DEMON, **same)
    with pytest.raises(ValueError, match=r"stream\.npz: .*phases\[1\]\.steps: 80 in the file"):
        record_stream(
            TaskQLearning(epsilon=0.1), [PHASES[0], Phase("suspended", 81)], 3, 11, DEMON, **same
        )
    with pytest.raises(ValueError, match=r"stream\.npz: .*observers: .* in the file"):
        record_stream(TaskQLearning(epsilon=0.1), PHASES, 3, 11, DEMON, checkpoint=checkpoint)
    assert checkpoint.path.exists()  # a refused checkpoint is left for the user to decide


def test_a_checkpoint_of_another_version_or_kind_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(horde.checkpoint, "VERSION", 3)
    checkpoint = _checkpoint_at_step_50(tmp_path)
    monkeypatch.undo()
    with pytest.raises(
        ValueError,
        match=r"stream\.npz: checkpoint format version 3; this horde "
        r"reads version 4",
    ):
        _stream("task", [StopAt()], checkpoint=checkpoint)
    # a learner's checkpoint is not a stream's, and the other way round
    horde.checkpoint.save(GQLambda(1, 2, 0.1, 0.0, 0.0), checkpoint.path)
    with pytest.raises(
        ValueError,
        match=r"stream\.npz: a checkpoint of a 'GQLambda', not of "
        r"'stream'",
    ):
        _stream("task", [StopAt()], checkpoint=checkpoint)
    checkpoint.path.unlink()
    _checkpoint_at_step_50(tmp_path)
    with pytest.raises(ValueError, match=r"a checkpoint of a 'stream', not of a learner"):
        horde.checkpoint.load(checkpoint.path)


class _Unsaveable(StreamObserver):
    """An observer with state but no get_state."""


def test_parts_that_cannot_checkpoint_are_refused_by_name_before_any_step(
    tmp_path: Path,
) -> None:
    checkpoint = StreamCheckpoint(tmp_path / "stream.npz", every=10)
    with pytest.raises(TypeError, match=r"observer0 \(_Unsaveable\) cannot be checkpointed"):
        run_stream(TaskQLearning(), PHASES, 2, 0, observers=[_Unsaveable()], checkpoint=checkpoint)
    with pytest.raises(TypeError, match="RandomBursts cannot be checkpointed"):
        run_stream(
            RandomBursts(max_burst_steps=3, epsilon=0.1), PHASES, 2, 0, checkpoint=checkpoint
        )
    assert not checkpoint.path.exists()
    with pytest.raises(ValueError, match="every must be a positive int"):
        StreamCheckpoint(tmp_path / "x.npz", every=0)


# --- SIGKILL in the middle of a run -------------------------------------------------------
KILL_PHASES = [Phase("wood", 300), Phase("suspended", 300)]


def killable_run(out: str, checkpoint: str, sleep_s: float) -> None:
    """The run the SIGKILL test starts in a subprocess: writes the record to ``out`` at the
    end (atomically, so that a killed run leaves none)."""
    from horde.provenance import atomic_write

    rec = record_stream(
        _bandit(),
        KILL_PHASES,
        2,
        5,
        DEMON,
        NOISY,
        observers=[StopAt(sleep_s=sleep_s)],
        checkpoint=StreamCheckpoint(Path(checkpoint), every=40),
    )

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **_arrays(rec))

    atomic_write(out, write)


@pytest.mark.subprocess
def test_a_stream_killed_with_sigkill_resumes_bit_for_bit(tmp_path: Path) -> None:
    repo = Path(__file__).resolve().parent.parent
    out, checkpoint = tmp_path / "record.npz", tmp_path / "stream.npz"
    code = (
        "import sys; from tests.test_stream_checkpoint import killable_run; "
        "killable_run(sys.argv[1], sys.argv[2], float(sys.argv[3]))"
    )
    command = [sys.executable, "-c", code, str(out), str(checkpoint)]
    # 600 steps of 10 ms: the kill comes after the first save (step 40), long before the end
    proc = subprocess.Popen([*command, "0.01"], cwd=repo, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)  # a few more saves: one may be mid-write when the kill comes
    os.kill(proc.pid, signal.SIGKILL)
    _, stderr = proc.communicate()
    assert proc.returncode == -signal.SIGKILL, stderr.decode()
    assert checkpoint.exists() and not out.exists()  # killed mid-run
    subprocess.run([*command, "0"], cwd=repo, check=True, capture_output=True)
    # no checkpoint left, nor a temporary file of a save the kill interrupted
    assert not checkpoint.exists() and not [p for p in tmp_path.iterdir() if p != out]
    with np.load(out, allow_pickle=False) as resumed:
        got = {name: resumed[name] for name in resumed.files}
    rec = record_stream(_bandit(), KILL_PHASES, 2, 5, DEMON, NOISY, observers=[StopAt()])
    _assert_identical(got, _arrays(rec))


def test_a_state_that_does_not_fit_is_named() -> None:
    from horde.robot.wheel import WheelBatch

    rng = np.random.default_rng(0)
    q = TaskQLearning()
    q.reset(2, rng)
    with pytest.raises(
        ValueError,
        match=r"q must be an array of float64 of shape \(2, 16, 2\); "
        r"got float64 of shape \(3, 16, 2\)",
    ):
        q.set_state({"q": np.zeros((3, 16, 2))})
    bandit = _bandit()
    bandit.reset(2, rng)
    state = bandit.get_state()
    with pytest.raises(ValueError, match="rng must be a PCG64 bit-generator state"):
        bandit.set_state(state | {"rng": {"bit_generator": "MT19937"}})
    with pytest.raises(ValueError, match="blocks must be an int >= 0"):
        bandit.set_state(state | {"blocks": -1})
    uniform = UniformRandom()
    uniform.reset(2, rng)
    with pytest.raises(ValueError, match=r"batch_size must be this behaviour's 2; the state has 3"):
        uniform.set_state({"batch_size": 3})
    wheel = WheelBatch("wood", 2)
    with pytest.raises(ValueError, match="wheel_speed is missing"):
        wheel.set_state({})
