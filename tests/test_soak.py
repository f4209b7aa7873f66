"""The soak: a small one runs, its memory check can fail, and paper/soak.md is its data's."""

from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from experiments import soak
from experiments.soak import monitor as soak_monitor
from experiments.soak import run as soak_run
from horde.learners import GQLambda, RetraceGQ, TreeBackupGQ
from horde.provenance import REPO_ROOT

SMALL = dict(
    stream_steps=3000, horde_steps=1000, horde_questions=20, warmup_steps=500, sample_every=500
)
_MEMORY_FIELDS = {f.name for f in dataclasses.fields(soak.MemoryCheckSettings)}


def soak_settings(spec: dict, **where: Path) -> soak.SoakSettings:
    """Settings from a flat ``spec``: the memory check's fields go to its group."""
    memory = soak.MemoryCheckSettings(**{k: v for k, v in spec.items() if k in _MEMORY_FIELDS})
    rest = {k: v for k, v in spec.items() if k not in _MEMORY_FIELDS}
    return soak.SoakSettings(memory=memory, **rest, **where)


def test_a_small_soak_runs_finite_and_writes_its_table(tmp_path: Path) -> None:
    settings = soak_settings(SMALL, out_dir=tmp_path, table=tmp_path / "soak.md")
    results = soak.main(settings)
    for key, steps in (("fig1_stream", 3000), ("horde", 1000)):
        r = results[key]
        assert r["steps"] == steps and r["finite"]
        assert [s[0] for s in r["rss_samples"]] == list(range(500, steps + 1, 500))
        assert r["rss_start_bytes"] == r["rss_samples"][0][1]  # the first sample after warm-up
        assert r["rss_end_bytes"] == r["rss_samples"][-1][1]
        assert 0 < r["max_abs_theta"] < 1e3
    # the demon has learnt something about stopping from full speed (a few steps, not 0)
    assert results["fig1_stream"]["prediction_level7_stop"] > 0.5
    on_disk = json.loads((tmp_path / soak.RESULTS_NAME).read_text())
    assert (tmp_path / "soak.md").read_text() == soak.render_table(on_disk)
    assert on_disk["settings"]["stream_steps"] == 3000
    assert on_disk["settings"]["learner"] == "retrace"  # recorded, as every setting


def test_memory_growth_after_warm_up_fails_the_soak(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    readings = iter(range(100_000_000, 10**12, 300_000))  # +300 kB at every sample
    monkeypatch.setattr(soak_monitor, "resident_bytes", lambda: next(readings))
    small = SMALL | {"warmup_steps": 1000, "horde_steps": 1500}  # step 500 is before the start
    settings = soak_settings(small, out_dir=tmp_path, table=tmp_path / "soak.md")
    with pytest.raises(SystemExit, match="resident memory grew by more than 1 MB"):
        soak.main(settings)
    results = json.loads((tmp_path / soak.RESULTS_NAME).read_text())
    # samples at 500, 1000, …, 3000: the start is the one at 1000, the end 4 samples later
    assert results["fig1_stream"]["rss_start_bytes"] == 100_000_000 + 300_000
    assert results["fig1_stream"]["rss_growth_bytes"] == 4 * 300_000
    assert not results["fig1_stream"]["memory_flat"]


def test_resident_memory_is_read_from_proc() -> None:
    assert 10_000_000 < soak.resident_bytes() < 100_000_000_000


def test_bad_soak_settings_are_named() -> None:
    with pytest.raises(ValueError, match="stream_steps must be a positive int"):
        soak.SoakSettings(stream_steps=0)
    with pytest.raises(ValueError, match=r"memory\.warmup_steps must be in"):
        soak_settings({"horde_steps": 100, "warmup_steps": 100})
    with pytest.raises(ValueError, match="sample_every must be a positive int"):
        soak.MemoryCheckSettings(sample_every=0)
    with pytest.raises(ValueError, match="max_growth_bytes must be an int >= 0"):
        soak.MemoryCheckSettings(max_growth_bytes=-1)


def test_results_from_before_the_memory_group_still_render() -> None:
    results = json.loads((REPO_ROOT / "data" / "soak" / soak.RESULTS_NAME).read_text())
    settings = dict(results["settings"])
    memory = settings.pop("memory", None)
    if memory is None:  # the committed file is itself of the flat layout
        memory = {k: settings[k] for k in _MEMORY_FIELDS}
    flat = results | {"settings": settings | memory}
    nested = results | {"settings": settings | {"memory": memory}}
    assert soak.render_table(flat) == soak.render_table(nested)
    odd = nested | {"settings": settings | {"memory": memory | {"sample_every": 12_345}}}
    assert "read every 12,345 steps" in soak.render_table(odd)


def test_the_committed_table_is_the_committed_data() -> None:
    data = REPO_ROOT / "data" / "soak" / soak.RESULTS_NAME
    results = json.loads(data.read_text())
    assert (REPO_ROOT / "paper" / "soak.md").read_text() == soak.render_table(results)
    for key in ("fig1_stream", "horde"):
        assert results[key]["finite"] and results[key]["memory_flat"]
        growth = max(results[key]["rss_growth_bytes"], results[key]["rss_peak_growth_bytes"])
        memory = results["settings"].get("memory", results["settings"])
        assert growth <= memory["max_growth_bytes"] == 1_000_000


# --- stopping and going on ------------------------------------------------------------------
# saves at steps 750, 1500, …: at 750 and 2250 the wheel spins (level 7), at 1500 it is at rest
RESUMABLE = SMALL | {"sample_every": 250, "checkpoint_every": 750, "horde_steps": 2000}


def _computed(results: dict) -> dict:
    """A results file without what it measures of the machine (wall times, memory), nor
    where it was written."""
    where = ("out_dir", "table")
    settings = {k: v for k, v in results["settings"].items() if k not in where}
    out = {key: value for key, value in results.items() if key not in ("metadata", "settings")}
    out["settings"] = settings
    for key in ("fig1_stream", "horde"):
        run = {k: v for k, v in results[key].items() if k not in soak.MEASURED_KEYS}
        run["rss_samples"] = [step for step, _ in run["rss_samples"]]  # when, not how much
        out[key] = run
    metadata = {k: v for k, v in results["metadata"].items() if k != "created_utc"}
    out["metadata"] = metadata | {"settings": settings}
    return out


class _Outage(Exception):
    pass


def _stop_at_sample(monkeypatch: pytest.MonkeyPatch, n: int, rss: int = 50_000_000) -> None:
    """The n-th memory sample raises (the process dies there); the others read ``rss``."""
    calls = iter(range(1, 10**9))

    def reading() -> int:
        if next(calls) == n:
            raise _Outage(f"stopped at sample {n}")
        return rss

    monkeypatch.setattr(soak_monitor, "resident_bytes", reading)


@pytest.fixture(scope="module")
def straight(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The results of a soak never stopped."""
    out = tmp_path_factory.mktemp("straight")
    return soak.main(soak_settings(RESUMABLE, out_dir=out, table=out / "soak.md"))


# samples 1-12 are the stream's (steps 250-3000), 13-20 the horde's: stop in the stream at step
# 2000 (resume at 1500), at 2500 (resume at 2250, the wheel spinning), in the horde at 1750
@pytest.mark.parametrize("stop_at_sample", [8, 10, 19])
def test_a_stopped_soak_resumes_to_the_same_results(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, stop_at_sample: int, straight: dict
) -> None:
    settings = soak_settings(RESUMABLE, out_dir=tmp_path / "b", table=tmp_path / "b.md")
    _stop_at_sample(monkeypatch, stop_at_sample, rss=50_000_000)
    with pytest.raises(_Outage):
        soak.main(settings)
    stream_done = stop_at_sample > 12  # the stream's 12 samples were taken
    assert soak.checkpoint_path(settings, "fig1_stream").exists()
    assert soak.checkpoint_path(settings, "horde").exists() == stream_done
    # the process that resumes sits on another baseline: memory is judged within each one
    _stop_at_sample(monkeypatch, 0, rss=90_000_000)
    resumed = soak.main(settings)
    assert _computed(resumed) == _computed(straight)
    assert not list((tmp_path / "b").glob("soak_checkpoint_*"))
    stream = resumed["fig1_stream"]
    if stream_done:  # finished in the first process: its result is reused, not redone
        assert len(stream["segments"]) == 1 and stream["rss_start_bytes"] == 50_000_000
    else:  # the first process saved at step 1500 or 2250 and died after; the rerun goes on
        first, second = stream["segments"]
        saved_at = 1500 if stop_at_sample == 8 else 2250
        assert (first["first_step"], first["last_step"]) == (0, saved_at)
        assert (second["first_step"], second["last_step"]) == (saved_at, 3000)
        # each process's memory is judged from its own warm-up on (500 steps after it began)
        assert (first["start_step"], second["start_step"]) == (500, saved_at + 500)
        assert first["rss_start_bytes"] == 50_000_000 and second["rss_start_bytes"] == 90_000_000
        assert first["memory_flat"] and second["memory_flat"] and stream["memory_flat"]
        assert "ran in several processes (fig1_stream in 2)" in (tmp_path / "b.md").read_text()


def test_a_soak_checkpoint_of_other_settings_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = soak_settings(RESUMABLE, out_dir=tmp_path, table=tmp_path / "soak.md")
    _stop_at_sample(monkeypatch, 5)
    with pytest.raises(_Outage):
        soak.main(settings)
    other = soak_settings(RESUMABLE | {"seed": 4}, out_dir=tmp_path, table=tmp_path / "soak.md")
    with pytest.raises(
        ValueError,
        match=r"soak_checkpoint_fig1_stream\.npz: .*other settings "
        r"\(seed: 0 in the file, 4 here\)",
    ):
        soak.main(other)
    with pytest.raises(ValueError, match="checkpoint_every must be 0 or a positive multiple"):
        soak_settings({"sample_every": 1000, "checkpoint_every": 1500})


def _saved_step(checkpoint: Path) -> int:
    """The step a soak checkpoint resumes at (-1: no whole checkpoint yet)."""
    try:
        with np.load(checkpoint, allow_pickle=False) as archive:
            header = json.loads(str(archive["header"]))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return -1
    return int(header["parts"]["progress"]["next_step"])


@pytest.mark.subprocess
def test_a_soak_killed_with_sigkill_and_rerun_gives_the_same_results(tmp_path: Path) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    small = RESUMABLE | {"stream_steps": 6000}  # the kill comes at step 750 or soon after
    group = {k: "memory." for k in _MEMORY_FIELDS}  # the memory check's flags are --memory.*
    flags = [
        x for k, v in small.items() for x in (f"--{group.get(k, '')}{k.replace('_', '-')}", str(v))
    ]

    def command(out: Path) -> list[str]:
        return [
            sys.executable,
            "-m",
            "experiments.soak",
            *flags,
            "--out-dir",
            str(out),
            "--table",
            str(out / "soak.md"),
        ]

    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        command(killed), cwd=REPO_ROOT, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL
    )
    checkpoint = killed / "soak_checkpoint_fig1_stream.npz"
    deadline = time.monotonic() + 120
    # the first save is at step 0 (before memory at start is read): wait for a later one
    while _saved_step(checkpoint) <= 0 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL
    assert checkpoint.exists() and not (killed / soak.RESULTS_NAME).exists()  # killed mid-run
    subprocess.run(command(killed), cwd=REPO_ROOT, check=True, capture_output=True)
    straight_dir = tmp_path / "straight"
    straight = soak.main(soak_settings(small, out_dir=straight_dir, table=straight_dir / "s.md"))
    resumed = json.loads((killed / soak.RESULTS_NAME).read_text())
    assert _computed(resumed) == _computed(json.loads(json.dumps(straight)))
    assert len(resumed["fig1_stream"]["segments"]) == 2
    assert sorted(p.name for p in killed.iterdir()) == sorted([soak.RESULTS_NAME, "soak.md"])


def test_the_monitor_keeps_every_measure_across_a_checkpoint(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    readings = iter([7, 5, 9, 6])
    monkeypatch.setattr(soak_monitor, "resident_bytes", lambda: next(readings))
    settings = soak_settings(SMALL | {"warmup_steps": 1000, "horde_steps": 2000}).memory
    thetas = iter([np.array([3.0]), np.array([-8.0]), np.array([1.0]), np.array([2.0])])
    first = soak.Monitor(settings, lambda: next(thetas))
    first.begin_segment(0)
    for step in (500, 1000):
        first.sample(step)
    state = json.loads(json.dumps(first.get_state()))  # as a checkpoint keeps it
    second = soak.Monitor(settings, lambda: next(thetas))
    second.set_state(state)
    assert second.get_state() == first.get_state()
    second.begin_segment(1000)
    for step in (1500, 2000):
        second.sample(step)
    result = second.result(2000, np.array([2.0]))
    assert result["max_abs_theta_sampled"] == 8.0  # at step 1000, before the checkpoint
    assert result["rss_samples"] == [[500, 7], [1000, 5], [1500, 9], [2000, 6]]
    # the first process starts at 5 (step 1000) and ends there; the second starts at 6 (2000)
    assert [(s["start_step"], s["rss_start_bytes"]) for s in result["segments"]] == [
        (1000, 5),
        (2000, 6),
    ]


def test_answer_bounds_are_each_questions_max_cumulant_over_one_minus_gamma() -> None:
    questions = soak.horde_questions(60)
    bounds = soak.answer_bounds(60)
    obs = (7, 1)  # the top level (the level cumulant's largest value), any mode
    for question, bound in zip(questions, bounds, strict=True):
        gamma = question.continuation(obs, 1, obs)
        assert bound == pytest.approx(abs(question.cumulant(obs, 1, obs)) / (1 - gamma))


def test_the_table_names_the_largest_demon_and_counts_those_past_their_bound() -> None:
    results = json.loads((REPO_ROOT / "data" / "soak" / "soak_results.json").read_text())
    horde = results["horde"] | {
        "largest_theta_demon": "level-ROTATE-0.9",
        "largest_theta_demon_answer_bound": 70.0,
    }
    for beyond, words in [(0, "no demon ends"), (12, "12 of 1000 demons end")]:
        text = soak.render_table(
            results | {"horde": horde | {"demons_beyond_twice_answer_bound": beyond}}
        )
        assert "demon `level-ROTATE-0.9`'s, whose true answer is at most 70" in text
        assert words in text


def test_the_first_checkpoint_is_saved_before_memory_at_start_is_read(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the first save makes its buffers (the full soak saw +1.5 MB once, at its first save):
    # it must come before the baseline, or a flat run would be judged as growing
    events: list[str] = []
    real_save = soak_run.save_state

    def recording_save(*args: object, **kwargs: object) -> None:
        events.append("save")
        real_save(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(soak_run, "save_state", recording_save)
    monkeypatch.setattr(soak_monitor, "resident_bytes", lambda: events.append("rss") or 1)
    soak.main(soak_settings(RESUMABLE, out_dir=tmp_path, table=tmp_path / "soak.md"))
    first_rss = events.index("rss")
    assert "save" in events[:first_rss]


def test_the_gq_soak_horde_shares_one_trace_per_policy_and_gamma() -> None:
    """GQ(λ)'s soak horde takes the grouped kernel (Horde(share_traces=True)): one trace per
    (π, γ, λ) group, far fewer than one per demon; a bounded learner with η > 0 has none."""
    learner = soak_run._HordeRun(soak.SoakSettings(learner="gq")).horde.learner
    groups = learner.trace_groups
    assert groups is not None
    assert 1 < len(np.unique(groups)) < learner.n_demons / 10
    assert soak_run._HordeRun(soak.SoakSettings()).horde.learner.trace_groups is None


@pytest.mark.parametrize(
    ("name", "cls"),
    [("gq", GQLambda), ("retrace", RetraceGQ), ("tree_backup", TreeBackupGQ)],
)
def test_the_learner_setting_reaches_both_runs_learners(name: str, cls: type) -> None:
    settings = soak_settings(SMALL | {"learner": name})
    stream = soak_run.Fig1Stream(settings).demons.learner
    horde = soak_run._HordeRun(settings).horde.learner
    for learner in (stream, horde):
        assert isinstance(learner, cls)
        # GQLambda's subclasses are the bounded ones: "gq" must give GQ(λ) itself
        assert (type(learner) is GQLambda) == (name == "gq")
        assert learner.eta.tolist() == [0.0 if learner is stream else 0.1] * learner.n_demons
    with pytest.raises(ValueError, match="learner must be one of"):
        soak.SoakSettings(learner="td")  # type: ignore[arg-type]


def _stream_theta(learner: str, steps: int = 3000) -> np.ndarray:
    run = soak_run.Fig1Stream(soak_settings(SMALL | {"learner": learner}))
    uniforms = run.action_rng.random((steps, 1))
    for t in range(steps):
        run.step(t, uniforms[t])
    return run.theta().copy()


def test_the_stream_learners_differ_as_their_traces_do() -> None:
    """π = STOP is deterministic, so Retrace's κ = λ min(1, ρ) and tree backup's κ = λ π(a|s)
    are both λ 1{a = STOP}: the same θ, bit for bit (tree backup's π comes from ρ); GQ(λ)'s
    trace carries ρ = 1/b, and its θ differs."""
    retrace = _stream_theta("retrace")
    np.testing.assert_array_equal(_stream_theta("tree_backup"), retrace)
    assert np.abs(_stream_theta("gq") - retrace).max() > 1e-3


def test_demons_past_twice_their_bound_are_counted_on_a_planted_horde() -> None:
    bounds = [1.0, 2.0, 0.0, 5.0, 3.0]
    theta = np.array(
        [
            [0.5, 2.0],  # exactly twice its bound: not past it
            [4.1, 0.0],  # past
            [0.0, 0.1],  # a 0 bound: past at any θ ≠ 0
            [1.0, -11.0],  # past, by a negative entry
            [-6.0, 5.9],  # exactly twice, negative: not past
        ]
    )
    assert soak_run.demons_past_bound(theta, bounds).tolist() == [False, True, True, True, False]
    with pytest.raises(ValueError, match="bounds"):
        soak_run.demons_past_bound(theta, bounds[:3])
    # the horde run reports them: count, names and the largest |θ| / bound (over bounds > 0)
    run = soak_run._HordeRun(soak_settings(SMALL | {"horde_questions": 5}))
    run.answer_bounds = bounds
    run.horde = SimpleNamespace(theta=theta, questions=run.horde.questions)  # type: ignore[assignment]
    extra = run.extra()
    names = [q.name for q in run.horde.questions]
    assert extra["demons_beyond_twice_answer_bound"] == 3
    assert extra["demons_beyond_twice_answer_bound_names"] == [names[1], names[2], names[3]]
    assert extra["max_abs_theta_over_bound"] == pytest.approx(11.0 / 5.0)
    assert extra["largest_theta_demon"] == names[3]


def test_gq_beside_the_soak_ran_the_same_settings_but_the_learner() -> None:
    """The page sets GQ(λ)'s own soak beside the bounded learner's: a fair comparison needs
    the same α, η, λ, ε, seed and questions (a short soak may differ in its run lengths)."""
    results = json.loads((REPO_ROOT / "data" / "soak" / soak.RESULTS_NAME).read_text())
    gq = soak_run.beside_results(results)
    assert gq is not None and soak_run.learner_of(gq) == "gq" != soak_run.learner_of(results)
    differs = soak_run.differing_settings(gq, results)
    assert "learner" in differs
    assert set(differs) <= {"learner", "stream_steps", "horde_steps"}
    assert soak_run.differing_settings(results, results) == []
