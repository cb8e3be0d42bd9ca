"""An interrupt loses nothing: real ``usv-mj`` processes stopped by SIGINT (sent to the process group, as a
terminal's Ctrl-C is) or SIGTERM, then resumed, end with the files of an uninterrupted run (the reference)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # real processes, started and stopped several times

ROOT = Path(__file__).resolve().parents[1]
TIMING = {"seconds", "time_s", "scenarios_per_s", "workers", "versions"}


def _cli(*args: str, **kwargs) -> subprocess.Popen:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "usv_mj.cli", *args], cwd=ROOT, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, **kwargs)


def _finish(*args: str) -> str:
    proc = _cli(*args)
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    return out


def _interrupt(log: Path, signum: int, lines: int, *args: str) -> str:
    """Start ``usv-mj *args``, send ``signum`` once ``log`` has ``lines`` lines, and return its stderr."""
    proc = _cli(*args)
    deadline = time.monotonic() + 300
    while not (log.exists() and log.read_text().count("\n") >= lines):
        assert proc.poll() is None, f"finished before the interrupt: {proc.communicate()}"
        assert time.monotonic() < deadline
        time.sleep(0.02)
    if signum == signal.SIGINT:
        os.killpg(proc.pid, signum)  # the whole group, workers included, as Ctrl-C in a terminal
    else:
        proc.send_signal(signum)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err
    assert err.count("\n") == 1 and "Traceback" not in err, err  # one line says what was kept
    assert f"interrupted by {signal.Signals(signum).name}: kept " in err and "--resume" in err
    return err


def _state(folder: Path) -> dict:
    return json.loads((folder / "run.json").read_text())


def _without_timing(value):
    if isinstance(value, dict):
        return {k: _without_timing(v) for k, v in value.items() if k not in TIMING}
    return value


def _same_recordings(a: Path, b: Path) -> None:
    names = sorted(p.name for p in a.glob("*.npz"))
    assert names and names == sorted(p.name for p in b.glob("*.npz"))
    for name in names:
        with np.load(a / name) as x, np.load(b / name) as y:
            assert sorted(x.files) == sorted(y.files)
            for key in x.files:
                np.testing.assert_array_equal(x[key], y[key], err_msg=f"{name}: {key}")


def test_simulate_stopped_by_sigint_resumes_to_the_uninterrupted_run(tmp_path):
    run = ["simulate", "--task", "crossing", "--controller", "straight", "--episodes", "6", "--time-limit", "5",
           "--record"]
    stopped, reference = tmp_path / "stopped", tmp_path / "reference"
    err = _interrupt(stopped / "episodes.jsonl", signal.SIGINT, 1, *run, "--num-envs", "2", "--out", str(stopped))
    kept = (stopped / "episodes.jsonl").read_text().count("\n")
    assert f"kept {kept} of 6 episodes" in err and 1 <= kept < 6
    assert _state(stopped)["status"] == "interrupted" and not (stopped / "summary.json").exists()
    assert len(list((stopped / "episodes").glob("*.npz"))) == kept  # each recording written with its line
    _finish("simulate", "--resume", str(stopped), "--num-envs", "3")  # another batch: only the speed changes
    _finish(*run, "--num-envs", "4", "--out", str(reference))
    assert _state(stopped)["status"] == "complete" and _state(stopped)["resumed"] == 1
    assert (stopped / "episodes.jsonl").read_text() == (reference / "episodes.jsonl").read_text()
    assert _without_timing(json.loads((stopped / "summary.json").read_text())) == \
        _without_timing(json.loads((reference / "summary.json").read_text()))
    _same_recordings(stopped / "episodes", reference / "episodes")
    assert (stopped / "trajectories.png").exists() and not (stopped / "partial").exists()


def test_evaluate_stopped_by_sigterm_resumes_to_the_uninterrupted_run(tmp_path, gl):
    run = ["evaluate", "--suite", "crossing", "--shield", "off", "--controller", "straight", "--episodes", "6",
           "--time-limit", "5", "--videos", "2", "--json"]
    stopped, reference = tmp_path / "stopped", tmp_path / "reference"
    _interrupt(stopped / "episodes.jsonl", signal.SIGTERM, 2, *run, "--num-envs", "2", "--out", str(stopped))
    assert _state(stopped)["status"] == "interrupted" and _state(stopped)["signal"] == "SIGTERM"
    with pytest.raises(AssertionError, match="differs from the run's --seed"):
        _finish("evaluate", "--resume", str(stopped), "--seed", "5")
    resumed = json.loads(_finish("evaluate", "--resume", str(stopped), "--num-envs", "1", "--json"))
    assert resumed == json.loads(_finish(*run, "--num-envs", "3", "--out", str(reference)))
    assert (stopped / "episodes.jsonl").read_text() == (reference / "episodes.jsonl").read_text()
    _same_recordings(stopped, reference)  # the two worst episodes, chosen across the interrupt
    assert sorted(p.name for p in stopped.glob("*.mp4")) == sorted(p.name for p in reference.glob("*.mp4"))


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_scenarios_generate_stopped_resumes_to_the_uninterrupted_dataset(tmp_path, signum):
    run = ["scenarios", "generate", "--distribution", "crossing", "--count", "120", "--seed", "4", "--workers", "2"]
    stopped, reference = tmp_path / "stopped", tmp_path / "reference"
    _interrupt(stopped / "partial" / "scenarios.jsonl", signum, 5, *run, "--out", str(stopped))
    manifest = json.loads((stopped / "manifest.json").read_text())  # the scenarios kept, marked incomplete
    assert manifest["complete"] is False and 5 <= manifest["count"] < 120
    assert all((stopped / row["file"]).exists() for row in manifest["files"])
    _finish("scenarios", "generate", "--resume", str(stopped))
    _finish(*run, "--out", str(reference))
    names = sorted(p.name for p in reference.glob("crossing_*.json"))
    assert len(names) == 120 and names == sorted(p.name for p in stopped.glob("crossing_*.json"))
    assert all((stopped / n).read_text() == (reference / n).read_text() for n in names)
    ours, theirs = (_without_timing(json.loads((f / "manifest.json").read_text())) for f in (stopped, reference))
    assert ours == theirs and ours["complete"] is True
