"""Sweeps: resumable, atomic, and the same through every executor."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from horde.provenance import REPO_ROOT, atomic_write_json
from horde.sweep import RunSpec, load_results, run_sweep


def square_run(settings: dict, seed: int) -> dict:
    """A pure run: its result depends only on (settings, seed)."""
    return {"value": settings["scale"] * seed**2, "seed": seed}


def failing_run(settings: dict, seed: int) -> dict:
    """Fails at seed ``fail_at`` while the file ``settings["while_exists"]`` exists."""
    if seed == settings["fail_at"] and Path(settings["while_exists"]).exists():
        raise RuntimeError("interrupted")
    return {"seed": seed}


def _specs(n: int, **settings: object) -> list[RunSpec]:
    return [RunSpec(name=f"run-seed={i}", settings=dict(settings), seed=i) for i in range(n)]


@pytest.mark.parametrize("executor", ["serial", "local"])
def test_sweep_writes_one_result_per_run(tmp_path: Path, executor: str) -> None:
    paths = run_sweep(square_run, _specs(4, scale=3), tmp_path, executor=executor, max_workers=2)
    assert [p.name for p in paths] == [f"run-seed={i}.json" for i in range(4)]
    assert [r["value"] for r in load_results(paths)] == [0, 3, 12, 27]
    record = json.loads(paths[1].read_text())
    assert record["metadata"]["seed"] == 1
    assert record["metadata"]["settings"] == {"scale": 3}
    assert "git_commit" in record["metadata"] and "horde_version" in record["metadata"]


def test_submitit_local_executor_gives_the_same_results(tmp_path: Path) -> None:
    local = run_sweep(square_run, _specs(2, scale=5), tmp_path / "a", executor="serial")
    cluster = run_sweep(square_run, _specs(2, scale=5), tmp_path / "b", executor="submitit-local")
    assert load_results(local) == load_results(cluster)


def test_interrupted_sweep_resumes_without_redoing_finished_runs(tmp_path: Path) -> None:
    outage = tmp_path / "outage"
    outage.touch()
    specs = _specs(4, fail_at=2, while_exists=str(outage))
    with pytest.raises(RuntimeError, match="interrupted"):
        run_sweep(failing_run, specs, tmp_path, executor="serial")
    done = sorted(p.name for p in tmp_path.glob("*.json"))
    assert done == ["run-seed=0.json", "run-seed=1.json"]  # nothing half-written for seed 2
    assert not list(tmp_path.glob(".*tmp*"))
    mtime = (tmp_path / "run-seed=0.json").stat().st_mtime_ns
    outage.unlink()
    paths = run_sweep(failing_run, specs, tmp_path, executor="serial")
    assert (tmp_path / "run-seed=0.json").stat().st_mtime_ns == mtime
    assert [r["seed"] for r in load_results(paths)] == [0, 1, 2, 3]


def test_a_finished_run_whose_settings_hold_a_path_in_the_repository_is_reused(
    tmp_path: Path,
) -> None:
    # run_metadata writes such a path relative to the repository; the check must compare it so
    specs = _specs(1, scale=2, out_dir=REPO_ROOT / "data" / "a_study")
    (path,) = run_sweep(square_run, specs, tmp_path, executor="serial")
    assert json.loads(path.read_text())["metadata"]["settings"]["out_dir"] == "data/a_study"
    mtime = path.stat().st_mtime_ns
    time.sleep(0.01)
    run_sweep(square_run, specs, tmp_path, executor="serial")
    assert path.stat().st_mtime_ns == mtime


def test_a_result_from_other_settings_or_seed_is_redone_not_reused(tmp_path: Path) -> None:
    run_sweep(square_run, _specs(2, scale=3), tmp_path, executor="serial")
    paths = run_sweep(square_run, _specs(2, scale=5), tmp_path, executor="serial")
    assert [r["value"] for r in load_results(paths)] == [0, 5]
    other_seed = [RunSpec(name="run-seed=1", settings={"scale": 5}, seed=7)]
    (path,) = run_sweep(square_run, other_seed, tmp_path, executor="serial")
    assert load_results([path]) == [{"value": 5 * 49, "seed": 7}]
    path.write_text("{not json")  # a corrupt file is redone too
    run_sweep(square_run, other_seed, tmp_path, executor="serial")
    assert load_results([path]) == [{"value": 5 * 49, "seed": 7}]


def test_settings_equal_only_as_python_values_are_redone(tmp_path: Path) -> None:
    # 1 == 1.0 == True in Python; as recorded settings they are three different sweeps
    for scale in (1, 1.0, True, 1):
        (path,) = run_sweep(square_run, _specs(1, scale=scale), tmp_path, executor="serial")
        recorded = json.loads(path.read_text())["metadata"]["settings"]["scale"]
        assert type(recorded) is type(scale)


def test_bad_sweep_arguments_are_named(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="executor must be one of"):
        run_sweep(square_run, _specs(1, scale=1), tmp_path, executor="cloud")
    with pytest.raises(ValueError, match="unique"):
        run_sweep(square_run, _specs(1, scale=1) * 2, tmp_path)
    with pytest.raises(ValueError, match="seed must be a non-negative int"):
        RunSpec(name="x", settings={}, seed=-1)
    with pytest.raises(ValueError, match="name must use only"):
        RunSpec(name="a/b", settings={}, seed=0)
    with pytest.raises(ValueError, match="max_workers"):
        run_sweep(square_run, _specs(1, scale=1), tmp_path, max_workers=0)


def test_the_submitit_executors_without_submitit_name_the_extra(tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "submitit", None)  # import fails: not installed
    message = r"^executor '.*' runs through submitit, which is not installed: .*'horde\[sweep\]'$"
    for executor in ("submitit-local", "slurm"):
        with pytest.raises(ImportError, match=message):
            run_sweep(square_run, _specs(1, scale=1), tmp_path, executor=executor)


def test_atomic_writes_get_ordinary_file_permissions(tmp_path: Path) -> None:
    path = atomic_write_json(tmp_path / "x.json", {"a": 1})
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


# --- kill -9 in the middle of a real sweep ---------------------------------------------------
# three behaviours give five run files (two alternations are also selection runs), enough for a
# kill between the first and the last; short phases keep the three sweeps under a minute
KILL_BEHAVIOURS = ["square_wave_task", "alternate_1", "alternate_5"]


def _curiosity_command(out_dir: Path) -> list[str]:
    """A small curiosity sweep through the CLI's documented flags (``--help``)."""
    return [
        sys.executable, "-m", "experiments.curiosity",
        "--behaviours", *KILL_BEHAVIOURS,
        "--noise-behaviours", "--distractor-behaviours",
        "--out-dir", str(out_dir),
        "--executor", "local", "--max-workers", "2",
        "--run.batch-size", "2",
        "--run.wood-steps", "2000", "--run.suspended-steps", "2000",
        "--run.min-hold-steps", "100", "--run.curve-every", "500",
    ]  # fmt: skip


def _run_files(out_dir: Path) -> list[Path]:
    """The result files; a writer's temporary files start with a dot and are not results."""
    return sorted(p for p in (out_dir / "runs").glob("*.json") if not p.name.startswith("."))


@pytest.mark.slow  # about 35 s: make test-slow runs it (CI does too)
@pytest.mark.subprocess
def test_a_sweep_killed_with_sigkill_resumes_to_the_same_results(tmp_path: Path) -> None:
    """SIGKILL the whole process group (parent and workers) once some but not all run files
    exist; the rerun redoes only the missing runs and ends with the results of a sweep that was
    never interrupted, and no file it reads is half-written."""
    repo = Path(__file__).resolve().parent.parent
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    subprocess.run(_curiosity_command(straight), cwd=repo, check=True, capture_output=True)

    proc = subprocess.Popen(
        _curiosity_command(killed),
        cwd=repo,
        start_new_session=True,  # its own process group: the pool's workers die with it
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 300
    while not _run_files(killed) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    survivors = _run_files(killed)
    assert 1 <= len(survivors) < len(KILL_BEHAVIOURS), (
        f"the kill came at {len(survivors)} of {len(KILL_BEHAVIOURS)} run files: make runs longer"
    )
    assert not (killed / "results.json").exists()
    for path in survivors:  # every file that exists is whole
        record = json.loads(path.read_text())
        assert set(record) == {"result", "metadata"}
    mtimes = {p.name: p.stat().st_mtime_ns for p in survivors}

    subprocess.run(_curiosity_command(killed), cwd=repo, check=True, capture_output=True)
    assert {p.name: p.stat().st_mtime_ns for p in survivors} == mtimes  # kept, not redone
    assert [p.name for p in _run_files(killed)] == [p.name for p in _run_files(straight)]
    assert load_results(_run_files(killed)) == load_results(_run_files(straight))
    assert not list((killed / "runs").glob(".*.tmp*"))  # a killed writer's leftovers are gone
    per_seed = (killed / "per_seed.csv").read_text()
    assert per_seed == (straight / "per_seed.csv").read_text()
    assert len(per_seed.splitlines()) > 2 * len(KILL_BEHAVIOURS)
    assert json.loads((killed / "results.json").read_text()) == json.loads(
        (straight / "results.json").read_text()
    )


def test_leftover_temporary_files_are_removed_and_never_read(tmp_path: Path) -> None:
    specs = _specs(2, scale=2)
    stale = tmp_path / ".run-seed=0.json.abc123.tmp.json"
    stale.write_text('{"result": {"value": 99')  # a writer killed mid-write
    other = tmp_path / ".notes.json.abc123.tmp.json"  # not this sweep's
    other.write_text("{}")
    paths = run_sweep(square_run, specs, tmp_path, executor="serial")
    assert [r["value"] for r in load_results(paths)] == [0, 2]
    assert not stale.exists() and other.exists()


def test_a_result_file_without_a_result_is_redone_and_never_loaded(tmp_path: Path) -> None:
    (path,) = run_sweep(square_run, _specs(1, scale=1), tmp_path, executor="serial")
    record = json.loads(path.read_text())
    path.write_text(json.dumps({"metadata": record["metadata"]}))  # settings match, no result
    with pytest.raises(ValueError, match=r"run-seed=0\.json: not a finished run's result"):
        load_results([path])
    run_sweep(square_run, _specs(1, scale=1), tmp_path, executor="serial")
    assert load_results([path]) == [{"value": 0, "seed": 0}]


def test_a_write_interrupted_before_its_rename_leaves_no_result_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The bytes are written, but the process dies before the rename (here: at the fsync):
    the result path must not exist, and the next sweep redoes the run."""

    def killed(fd: int) -> None:
        raise KeyboardInterrupt("killed while writing")

    monkeypatch.setattr(os, "fsync", killed)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(square_run, _specs(1, scale=4), tmp_path, executor="serial")
    assert not (tmp_path / "run-seed=0.json").exists()
    monkeypatch.undo()
    (path,) = run_sweep(square_run, _specs(1, scale=4), tmp_path, executor="serial")
    assert load_results([path]) == [{"value": 0, "seed": 0}]
