"""Imitation training (training.dagger, ``usv-mj train``) and trained policies as controllers.

References: the expert's own labels on a fixed set of states (the student's action error is measured against
them); an uninterrupted run of the same command (a resumed run must end with bit-identical weights); the file
layout documented in usv_mj/cli/train.py.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from training import ModelConfig
from training.dagger import DaggerConfig, DaggerTrainer
from usv_mj.cli import main
from usv_mj.control import BaselineController
from usv_mj.envs import RslRlVecEnv
from usv_mj.tasks import task_config

ROOT = Path(__file__).resolve().parents[1]
SMALL = ModelConfig(d_model=32, d_ff=64, obs_hidden=32, state_hidden=(64, 64), hidden_dims=(64, 64))
"""A small GGT (same structure, narrower) so that the learning test fits the time budget on one thread."""
TRAIN = ["train", "--task", "crossing", "--model", "mlp", "--d-model", "32", "--envs", "8", "--iterations", "2",
         "--round-steps", "60", "--eval-episodes", "2", "--time-limit", "8", "--seed", "3"]


@pytest.fixture(autouse=True)
def one_thread():
    torch.set_num_threads(1)


def _fixed_states(steps: int = 60, b: int = 8):
    """States visited by the expert in sims 0..7 of crossing (never a training sim) and its labels there."""
    env = RslRlVecEnv(task_config("crossing"), num_envs=b, seed=0, sim_ids=range(b))
    expert = BaselineController()
    obs, labels, states = env.get_observations(), [], []
    for _ in range(steps):
        label = torch.as_tensor(np.asarray(expert(env.core)), dtype=torch.float32).clamp(-1, 1)
        states.append(obs.clone())
        labels.append(label)
        obs, *_ = env.step(label)
    return torch.cat(states), torch.cat(labels)


def test_dagger_loss_and_action_error_against_the_expert_fall():
    states, labels = _fixed_states()
    config = DaggerConfig(rounds=2, steps_per_round=80, updates=120, batch_size=256, eval_episodes=1,
                          eval_num_envs=1)
    trainer = DaggerTrainer("crossing", task_config("crossing", time_limit_s=3.0), SMALL, config, 8, 0,
                            {"time_limit_s": 3.0})

    def action_error() -> float:
        with torch.no_grad():
            trainer.actor.eval()
            return float(((trainer.actor(states) - labels) ** 2).mean())

    before = action_error()
    rows = [trainer.run_round() for _ in range(2)]
    after = action_error()
    assert rows[0]["beta"] == 1.0 and rows[0]["expert_share"] == 1.0  # round 0: behaviour cloning
    assert rows[1]["beta"] == 0.5 and 0.3 < rows[1]["expert_share"] < 0.7  # then the β mixture
    assert rows[1]["dataset"] == 2 * 8 * 80  # aggregated over the rounds
    for model in (trainer.actor, trainer.critic):  # normalisers learned every visited observation
        assert int(model.obs_normalizer.count) == 2 * 8 * 80
    assert rows[0]["loss_last"] < 0.3 * rows[0]["loss_first"]
    assert after < 0.3 * before, (before, after)


def _cli(*args: str) -> subprocess.Popen:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "usv_mj.cli", *args], cwd=ROOT, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)


def _finish(*args: str) -> str:
    proc = _cli(*args)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return out


def _weights(path: Path) -> dict:
    checkpoint = torch.load(path, weights_only=False)
    return {f"{part}.{k}": v for part in ("actor_state_dict", "critic_state_dict")
            for k, v in checkpoint[part].items()}


def _loads_into_rsl_rl(path: Path) -> None:
    """rsl-rl's OnPolicyRunner, built from the checkpoint's ModelConfig, loads it as training/checkpoint.py says."""
    from rsl_rl.runners import OnPolicyRunner

    checkpoint = torch.load(path, weights_only=False)
    config = ModelConfig.from_model_kwargs(**checkpoint["infos"]["model"])
    env = RslRlVecEnv(task_config("crossing"), num_envs=4, seed=0)
    train_cfg = {"num_steps_per_env": 4, "save_interval": 100, "obs_groups": config.obs_groups(),
                 "actor": config.actor_cfg(), "critic": config.critic_cfg(),
                 "algorithm": {"class_name": "PPO", "num_mini_batches": 1}}
    runner = OnPolicyRunner(env, train_cfg, log_dir=None, device="cpu")
    runner.load(str(path), load_cfg={"actor": True, "critic": True, "iteration": False})
    for part, model in (("actor_state_dict", runner.alg.actor), ("critic_state_dict", runner.alg.critic)):
        for name, value in model.state_dict().items():
            torch.testing.assert_close(value, checkpoint[part][name], rtol=0, atol=0)


@pytest.mark.slow
def test_train_writes_the_run_folder_and_resumes_after_sigint_to_the_same_weights(tmp_path):
    reference, stopped = tmp_path / "reference", tmp_path / "stopped"
    _finish(*TRAIN, "--out", str(reference))
    names = {p.name for p in reference.iterdir()}
    assert {"run.json", "config.json", "rounds.jsonl", "checkpoints", "model.pt", "curve.csv", "curve.png",
            "summary.json"} <= names and "partial" not in names
    assert sorted(p.name for p in (reference / "checkpoints").iterdir()) == [f"round_{k:04d}.pt" for k in range(2)]
    config = json.loads((reference / "config.json").read_text())
    assert config["versions"]["usv_mj"] and config["model_config"]["encoder"] == "mlp"
    curve = (reference / "curve.csv").read_text().splitlines()
    assert len(curve) == 3 and curve[0].startswith("round,samples,labels_kept,beta")
    checkpoint = torch.load(reference / "model.pt", weights_only=False)
    assert checkpoint["iter"] == 2 and checkpoint["infos"]["method"] == "dagger"
    _loads_into_rsl_rl(reference / "model.pt")

    proc = _cli(*TRAIN, "--out", str(stopped))
    log, deadline = stopped / "rounds.jsonl", time.monotonic() + 240
    while not (log.exists() and log.read_text().count("\n") >= 1):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted by SIGINT: kept 1 of 2 rounds" in err and "--resume" in err and "Traceback" not in err
    assert json.loads((stopped / "run.json").read_text())["status"] == "interrupted"
    assert not (stopped / "model.pt").exists()
    with pytest.raises(AssertionError, match="differs from the run's --seed"):
        _finish("train", "--resume", str(stopped), "--seed", "4")
    _finish("train", "--resume", str(stopped))
    ours, theirs = _weights(stopped / "model.pt"), _weights(reference / "model.pt")
    assert ours.keys() == theirs.keys()
    for name in ours:
        torch.testing.assert_close(ours[name], theirs[name], rtol=0, atol=0, msg=name)
    # a trained policy is a controller of simulate, through the same metrics
    sim = tmp_path / "sim"
    report = json.loads(_finish("simulate", "--task", "crossing", "--controller", f"policy:{stopped / 'model.pt'}",
                                "--episodes", "2", "--time-limit", "4", "--out", str(sim), "--json"))
    assert report["episodes"] == 2
    assert len((sim / "episodes.jsonl").read_text().splitlines()) == 2
    assert json.loads((sim / "run.json").read_text())["arguments"]["controller"].startswith("policy:")


def test_policy_controller_refuses_bad_paths_and_methods_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_text("not a checkpoint")
    for args, message in [
        (["simulate", "--task", "crossing", "--controller", f"policy:{tmp_path / 'none.pt'}"], "no file"),
        (["simulate", "--task", "crossing", "--controller", f"policy:{bad}", "--out", str(tmp_path / "s")],
         "is not a torch checkpoint"),
        (["simulate", "--task", "crossing", "--controller", "nonsense"], "unknown controller"),
        (["train", "--task", "crossing", "--method", "ppo", "--out", str(tmp_path / "t")], "not available yet"),
        (["train", "--task", "crossing", "--recurrent", "--out", str(tmp_path / "t")], "not available with"),
    ]:
        assert main(args) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
