"""Run folders (usv_mj.runs): refusal of a used folder, the state file, the JSON-lines log, interrupts, resume."""

import json
import os
import signal

import pytest

from usv_mj import runs
from usv_mj.runs import Interrupted, Run, check_resume, guard, interrupts, protected


def test_a_non_empty_folder_is_refused_unless_overwrite_and_overwrite_clears_only_a_run(tmp_path):
    out = tmp_path / "run"
    run = Run.start(out, "evaluate", {"episodes": 2})
    assert json.loads((out / "run.json").read_text())["status"] == "running"
    (out / "episodes.jsonl").write_text("{}\n")
    with pytest.raises(ValueError, match="is not empty; give --overwrite"):
        Run.start(out, "evaluate", {"episodes": 2})
    assert (out / "episodes.jsonl").exists()  # nothing was touched by the refusal
    run = Run.start(out, "evaluate", {"episodes": 3}, overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == ["run.json"] and run.arguments == {"episodes": 3}
    stranger = tmp_path / "notes"
    stranger.mkdir()
    (stranger / "thesis.tex").write_text("precious")
    with pytest.raises(ValueError, match="does not hold a usv-mj run"):
        Run.start(stranger, "evaluate", {}, overwrite=True)
    assert (stranger / "thesis.tex").read_text() == "precious"


def test_rows_drop_a_line_torn_by_a_hard_kill(tmp_path):
    run = Run.start(tmp_path / "run", "simulate", {})
    run.append("episodes.jsonl", {"episode": 0})
    run.append("episodes.jsonl", {"episode": 1})
    with (run.path / "episodes.jsonl").open("a") as handle:
        handle.write('{"episode": 2, "outc')  # what a SIGKILL in the middle of a write leaves
    assert run.rows("episodes.jsonl") == [{"episode": 0}, {"episode": 1}]
    assert (run.path / "episodes.jsonl").read_text() == '{"episode": 0}\n{"episode": 1}\n'


def test_resume_keeps_the_saved_arguments_and_refuses_a_changed_one(tmp_path):
    saved = {"task": "port", "episodes": 20, "seed": 3, "time_limit": None}
    assert check_resume(saved, {"task": None, "episodes": 20, "seed": None, "time_limit": None}, {}) == saved
    with pytest.raises(ValueError, match="--seed 4 differs from the run's --seed 3"):
        check_resume(saved, {"seed": 4}, {})
    run = Run.start(tmp_path / "run", "simulate", saved)
    run.complete()
    with pytest.raises(ValueError, match="that run is complete"):
        Run.load(run.path, "simulate")
    run.update(status="interrupted")
    with pytest.raises(ValueError, match="holds a 'simulate' run, not 'evaluate'"):
        Run.load(run.path, "evaluate")
    with pytest.raises(ValueError, match="no run.json there"):
        Run.load(tmp_path, "simulate")
    assert Run.load(run.path, "simulate").arguments == saved


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_raises_interrupted_but_waits_for_a_protected_section(signum):
    finished = []
    with interrupts():
        with pytest.raises(Interrupted) as caught:
            with protected():
                os.kill(os.getpid(), signum)
                finished.append("write")  # the protected write completes before the interrupt is delivered
        assert finished == ["write"] and caught.value.exit_code == 128 + signum
        with pytest.raises(Interrupted):
            os.kill(os.getpid(), signum)
            for _ in range(10**6):  # the handler runs between bytecodes
                pass
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handlers restored


def test_guard_marks_the_run_interrupted_and_says_what_was_kept_in_one_line(tmp_path, capsys):
    run = Run.start(tmp_path / "run", "simulate", {"episodes": 5})

    def work():
        run.append("episodes.jsonl", {"episode": 0})
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(10**7):
            pass
        return 0

    assert guard(lambda: run, work, lambda: "1 of 5 episodes", "simulate") == 143
    state = json.loads((run.path / runs.STATE_FILE).read_text())
    assert state["status"] == "interrupted" and state["signal"] == "SIGTERM"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "kept 1 of 5 episodes" in err and f"--resume {run.path}" in err


@pytest.mark.parametrize("bad", [["--count", "0"], ["--seed", "-1"], ["--workers", "0"], ["--start-index", "-3"],
                                 ["--distribution", "nope"]])
def test_scenarios_generate_checks_every_argument_before_making_the_folder(tmp_path, capsys, bad):
    from usv_mj.cli import main

    out = tmp_path / "data"
    assert main(["scenarios", "generate", *bad, "--out", str(out)]) == 2
    assert not out.exists() and capsys.readouterr().err.count("\n") == 1
