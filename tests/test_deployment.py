"""Algorithm 2's deployment loop, the episode runner and the simulate / evaluate commands."""

import json

import numpy as np
import pytest

from usv_mj.cli import main
from usv_mj.control import BaselineController
from usv_mj.control.deployment import Deployment, DeploymentConfig, collision_risk
from usv_mj.control.episodes import run_episodes
from usv_mj.scenarios import generate
from usv_mj.tasks import MaritimeEnv, task_config
from usv_mj.tasks.perception import Perception


def perception_of(ego, vessel, obstacle=None):
    """A one-sim perception: ego and one vessel as (north, east, psi, u), optional circle (north, east, r)."""
    eta = lambda s: np.array([[s[0], s[1], s[2]]])  # noqa: E731
    nu = lambda s: np.array([[s[3], 0.0, 0.0]])  # noqa: E731
    centre = np.zeros((1, 1, 2)) if obstacle is None else np.array([[obstacle[:2]]])
    return Perception(eta(ego), nu(ego), eta(vessel)[:, None], nu(vessel)[:, None], np.array([[True]]), centre,
                      np.array([[0.0 if obstacle is None else obstacle[2]]]), np.array([[obstacle is not None]]))


def test_collision_risk_decays_with_tcpa_and_dcpa():
    config = DeploymentConfig(risk_time_s=10.0, risk_distance_m=15.0)
    length = np.array([[16.0, 12.0]])
    # Head-on, 5 + 5 m/s closing from 100 m + the touching distance (14 m): tcpa = 11.4 s, dcpa = 0.
    perception = perception_of((0, 0, 0, 5.0), (114.0, 0, np.pi, 5.0))
    assert collision_risk(perception, config, length)[0] == pytest.approx(np.exp(-11.4 / 10.0), rel=1e-6)
    # Opening vessel: no risk; a parallel course 45 m abeam: exp(-(45 - 14) / 15) at the CPA.
    assert collision_risk(perception_of((0, 0, 0, 5.0), (-100.0, 0, np.pi, 5.0)), config, length)[0] == 0.0
    # Static circle 30 m ahead with radius 10: clearance 30 - 10 - 8 = 12 m -> exp(-12 / 15).
    perception = perception_of((0, 0, 0, 5.0), (-1e4, 0, 0, 0.0), obstacle=(30.0, 0.0, 10.0))
    assert collision_risk(perception, config, length)[0] == pytest.approx(np.exp(-12 / 15), rel=1e-6)


def test_abort_after_too_many_emergency_decisions():
    scenario = generate("crossing", 0, 0)
    env = MaritimeEnv(task_config("crossing"), num_envs=1, seed=0, scenarios=[scenario])
    config = DeploymentConfig(shield=False, risk_critical=1e-9, max_emergency_steps=3)
    deployment = Deployment(env, lambda e: np.zeros((1, 2)), config)
    outcomes = [deployment.step().episodes for _ in range(5)]
    ended = [e for step in outcomes for e in step]
    assert ended and ended[0]["outcome"] == "aborted" and ended[0]["emergency_steps"] == 4
    assert len(ended[0]) > 10 and ended[0]["decisions"] == 4


def test_shield_counts_reach_the_episode_metrics():
    # Reference: the shield's own per-decision record (Deployment.last["shield"]), summed here per sim. Full
    # ahead for 20 s through a port (quays and traffic ahead) is not always safe, so the shield must modify
    # decisions in both sims; each episode's counts must be the sum of its 200 decisions' records.
    env = MaritimeEnv(task_config("port", time_limit_s=20.0), num_envs=2, seed=1)
    deployment = Deployment(env, lambda e: np.tile([0.0, 1.0], (2, 1)), DeploymentConfig(shield=True))
    episodes, modified, infeasible = [], np.zeros(2), np.zeros(2)
    for _ in range(200):
        result = deployment.step()
        record = deployment.last["shield"]
        modified += record.modified
        infeasible += record.relaxed | record.emergency
        episodes += result.episodes
    assert len(episodes) == 2 and (modified > 0).all()
    for info in episodes:
        assert info["decisions"] == 200
        assert info["outcome"] in {"timeout", "collision", "success", "out_of_bounds"}
    assert sorted(info["shield_interventions"] for info in episodes) == sorted(modified)
    assert sorted(info["shield_infeasible"] for info in episodes) == sorted(infeasible)


def test_evaluate_and_simulate_commands(tmp_path, capsys, gl):
    out = tmp_path / "ev"
    assert main(["evaluate", "--suite", "edge_cases", "--controller", "straight", "--episodes", "2", "--num-envs", "2",
                 "--time-limit", "8", "--videos", "1", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"episodes", "collision_rate", "min_distance_mean", "min_distance_median", "min_distance_p05",
                           "min_distance_min", "intervention_rate", "infeasible_count", "outcomes"}
    assert report["episodes"] == 2 and sum(report["outcomes"].values()) == 2
    assert len(list(out.glob("worst0_*.mp4"))) == 1 and (out / "episodes.jsonl").exists()
    out = tmp_path / "sim"
    assert main(["simulate", "--task", "crossing", "--controller", "straight", "--episodes", "2", "--num-envs", "2",
                 "--time-limit", "5", "--record", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert {"episodes", "success_rate", "collision_rate", "ccr", "mean_path_length", "min_distance"} <= set(report)
    assert (out / "trajectories.png").stat().st_size > 10_000 and len(list((out / "episodes").glob("*.npz"))) == 2


def test_run_episodes_counts_a_fixed_episode_set():
    episodes = run_episodes("crossing", 3, seed=1, num_envs=2, time_limit_s=3.0)
    assert [e["episode"] for e in episodes] == [0, 1, 2] and not any("env" in e for e in episodes)
    assert all(e["outcome"] == "timeout" and e["task"] == "crossing" for e in episodes)
    assert [e["episode"] for e in run_episodes("crossing", [4, 2], seed=1, num_envs=8, time_limit_s=0.5)] == [2, 4]
    with pytest.raises(ValueError, match="episodes must be an integer >= 1"):
        run_episodes("crossing", 0, seed=1)
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        run_episodes("crossing", 2, seed=1, num_envs=0)


def test_episodes_depend_on_task_seed_and_index_only():
    """``num_envs`` changes only the speed: B = 1, 3 and 4 give the same metrics for every episode, and episode k
    is what a one-sim env with ``sim_ids=[k]`` plays first on its own (no runner, auto-reset: the reference)."""
    config = DeploymentConfig(shield=False)  # the emergency layer on, as `simulate` runs it
    runs = {b: run_episodes("port", 4, seed=2, num_envs=b, config=config, time_limit_s=6.0) for b in (1, 3, 4)}
    assert runs[1] == runs[3] == runs[4]
    assert len({e["scenario_index"] for e in runs[1]}) == 4
    for k in (0, 3):
        env = MaritimeEnv(task_config("port", time_limit_s=6.0), num_envs=1, seed=2, sim_ids=[k])
        deployment = Deployment(env, BaselineController(), config)
        ended = []
        while not ended:
            ended = deployment.step().episodes
        skip = {"env", "episode", "task"}
        assert {key: v for key, v in ended[0].items() if key not in skip} == \
            {key: v for key, v in runs[1][k].items() if key not in skip}


def test_the_step_hook_sees_the_final_state_before_the_reset():
    seen = []

    def on_step(deployment, step, ended):
        for info in ended:  # the sim has not been reset yet: its clock is at the episode's end
            seen.append((info["episode"], float(deployment.env.world.time[info["env"]]), info["time_s"]))

    run_episodes("crossing", 3, seed=0, controller=lambda env: (lambda e: np.tile([0.0, 0.8], (e.num_envs, 1))),
                 num_envs=2, on_step=on_step, time_limit_s=2.0)
    assert sorted(k for k, _, _ in seen) == [0, 1, 2] and all(t == end == pytest.approx(2.0) for _, t, end in seen)


@pytest.mark.parametrize("bad", [["--seed", "-1"], ["--time-limit", "nan"], ["--episodes", "0"], ["--num-envs", "0"],
                                 ["--videos", "-1"], ["--time-limit", "1e9"]])
def test_bad_arguments_leave_no_run_folder(tmp_path, capsys, bad):
    out = tmp_path / "run"
    assert main(["evaluate", "--suite", "crossing", *bad, "--out", str(out)]) == 2
    assert not out.exists() and capsys.readouterr().err.count("\n") == 1


def test_a_used_run_folder_is_refused_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "run"
    run = ["simulate", "--task", "crossing", "--controller", "straight", "--episodes", "1", "--time-limit", "1",
           "--out", str(out), "--json"]
    assert main(run) == 0
    (out / "stale.npz").write_text("an earlier run's file")
    assert main(run) == 2 and "is not empty; give --overwrite" in capsys.readouterr().err
    assert main([*run, "--overwrite"]) == 0 and not (out / "stale.npz").exists()
    assert main(["simulate", "--resume", str(out)]) == 2 and "complete; nothing to resume" in capsys.readouterr().err


def test_a_reset_of_one_sim_leaves_what_the_others_perceive_and_do():
    # Reference: the same two sims stepped without the reset. A reset of sim 1 once re-read sim 0's sensors and
    # advanced its encounter tracker, so the expert (and the shield) of sim 0 acted on a different perception.
    def run(reset_at):
        env = MaritimeEnv(task_config("edge_case", time_limit_s=250.0), num_envs=2, seed=0, auto_reset=False)
        env.reset(np.arange(2), episodes=[0, 1])
        deployment = Deployment(env, BaselineController(), DeploymentConfig(shield=False))
        trajectory = []
        for t in range(40):
            if t == reset_at:
                before = (env.perception.ego_eta[0].copy(), env.ego_tracker.state[0].copy(), env.trg.adjacency[0].copy())
                env.reset(np.array([1]), episodes=[7])
                after = (env.perception.ego_eta[0], env.ego_tracker.state[0], env.trg.adjacency[0])
                assert all(np.array_equal(a, b) for a, b in zip(before, after))
            deployment.step()
            trajectory.append(env.world.eta()[0].copy())
        return np.array(trajectory)

    assert np.array_equal(run(-1), run(30))
