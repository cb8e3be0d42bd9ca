"""GGT-TPPO as rsl-rl 5.5.1 models (training.models, training.model_config, training.distribution, training.context).

References: a hand count of the parameters; torch's Normal; rsl-rl's own RolloutStorage for the recurrent
update path (its padded replay must equal the step-by-step rollout); rsl-rl's OnPolicyRunner on the real env.
"""

import contextlib
import copy
import io

import pytest
import torch
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict
from torch.distributions import Normal

from training.context import PreviousRewardEnv
from training.distribution import BoundedGaussianDistribution
from training.model_config import ModelConfig
from training.models import AgentModel
from usv_mj.envs import RslRlVecEnv
from usv_mj.tasks import task_config

torch.set_num_threads(1)

SMALL = ModelConfig(d_model=16, num_heads=2, d_ff=32, obs_hidden=8, state_hidden=(16, 16), flat_hidden=16,
                    hidden_dims=(16, 16), rnn_hidden_dim=8)
VARIANTS = [("ggt", "trg"), ("ggt", "full"), ("mlp", "trg"), ("gnn", "trg")]
N = 6


def observation(batch: tuple[int, ...], seed: int = 0) -> TensorDict:
    """Observation groups shaped as RslRlVecEnv's (plus previous_reward), N = 6 slots, two of them empty."""
    g = torch.Generator().manual_seed(seed)
    mask = torch.ones(*batch, N, dtype=torch.bool)
    mask[..., 4:] = False
    entities = torch.randn(*batch, N, 16, generator=g) * mask.unsqueeze(-1)
    upper = torch.rand(*batch, N, N, generator=g) < 0.4
    pairs = mask.unsqueeze(-1) & mask.unsqueeze(-2)
    adjacency = (upper | upper.transpose(-1, -2)) & pairs | torch.eye(N, dtype=torch.bool)
    groups = {"ego": torch.randn(*batch, 9, generator=g), "task": torch.randn(*batch, 6, generator=g),
              "z_dyn": torch.randn(*batch, 8, generator=g), "entities": entities, "entity_mask": mask,
              "adjacency": adjacency, "previous_reward": torch.randn(*batch, 1, generator=g)}
    return TensorDict(groups, batch_size=list(batch))


def build(config: ModelConfig, obs: TensorDict, role: str) -> AgentModel:
    cfg = config.actor_cfg() if role == "actor" else config.critic_cfg()
    cfg.pop("class_name")
    return AgentModel(obs, config.obs_groups(), role, 2 if role == "actor" else 1, **cfg)


def test_model_config_validates_its_fields():
    with pytest.raises(ValueError, match=r"ModelConfig.encoder must be one of \('ggt', 'mlp', 'gnn'\), got 'cnn'"):
        ModelConfig(encoder="cnn")
    with pytest.raises(ValueError, match=r"ModelConfig.d_model = 100 must be a multiple of num_heads = 3"):
        ModelConfig(d_model=100, num_heads=3)
    with pytest.raises(ValueError, match=r"ModelConfig.init_std must be a finite number in \(0.05, 1\), got 1.5"):
        ModelConfig(init_std=1.5)
    with pytest.raises(ValueError, match=r"ModelConfig.hidden_dims must be a non-empty tuple"):
        ModelConfig(hidden_dims=())
    assert ModelConfig.from_model_kwargs(**ModelConfig(d_model=64).model_kwargs()) == ModelConfig(d_model=64)


def test_model_refuses_an_obs_set_without_its_groups():
    obs = observation((2,))
    config = SMALL.replace(recurrent=True)
    groups = {"actor": ["ego", "task", "z_dyn", "entities", "entity_mask", "adjacency"]}
    with pytest.raises(ValueError, match=r"obs_groups\['actor'\] = .* lacks \['previous_reward'\].*PreviousRewardEnv"):
        AgentModel(obs, groups, "actor", 2, **config.model_kwargs())


def test_bounded_gaussian_std_starts_at_init_and_never_leaves_its_bounds():
    dist = BoundedGaussianDistribution(2, init_std=0.3, std_range=(0.05, 1.0))
    torch.testing.assert_close(dist.current_std(), torch.full((2,), 0.3))
    mean = torch.randn(5, 2)
    dist.update(mean)
    actions = torch.randn(5, 2)
    torch.testing.assert_close(dist.log_prob(actions), Normal(mean, 0.3).log_prob(actions).sum(-1))
    for logit in (-1e4, 1e4):
        with torch.no_grad():
            dist.std_logit.fill_(logit)
        std = dist.current_std().detach()
        assert 0.05 <= float(std.min()) and float(std.max()) <= 1.0
    assert [name for name, _ in dist.named_parameters()] == ["std_logit"]


def hand_count(config: ModelConfig, outputs: int, zdyn: int = 8, tokens: int = 16) -> int:
    """Parameters of one AgentModel (ggt, recurrent, z_dyn and r_{t-1} on) counted layer by layer by hand."""
    def linear(i, o):
        return i * o + o
    d, s = config.d_model, config.state_hidden[-1]
    state = linear(9 + 6 + zdyn, config.state_hidden[0]) + linear(config.state_hidden[0], s)  # MLP_state
    embed = linear(tokens, config.obs_hidden) + linear(config.obs_hidden, d) + linear(s, d)  # MLP_obs, W z_state
    layer = linear(d, 3 * d) + linear(d, d) + linear(d, config.d_ff) + linear(config.d_ff, d) + 2 * 2 * d
    transformer = config.num_layers * layer + 2 * d  # final LayerNorm (pre-LN)
    fused, h = d + s, config.rnn_hidden_dim
    gru = 3 * ((fused + zdyn + 2 + 1) * h + h * h + 2 * h)
    widths = [fused + zdyn + h, *config.hidden_dims, outputs]
    heads = sum(linear(i, o) for i, o in zip(widths[:-1], widths[1:]))
    return state + embed + transformer + gru + heads + (2 if outputs == 2 else 0)  # the std parameters


def test_parameter_count_of_the_paper_configuration():
    """ggt, d_model 128, 2 layers x 4 heads, d_ff 512, MLP_state 2 x 128, heads 3 x 256, GRU 128 (§3.4.4, §3.5.3)."""
    config = ModelConfig(recurrent=True)
    obs = observation((1,))
    counts = {role: sum(p.numel() for p in build(config, obs, role).parameters()) for role in ("actor", "critic")}
    assert counts == {"actor": hand_count(config, 2), "critic": hand_count(config, 1)}
    print(f"\nGGT-TPPO d_model 128 + GRU: actor {counts['actor']:,}, critic {counts['critic']:,}, "
          f"total {sum(counts.values()):,} parameters (paper Table 8 claims 15 M)")


@pytest.mark.parametrize("recurrent", [False, True])
@pytest.mark.parametrize("encoder, attention", VARIANTS)
def test_gradients_reach_every_parameter(encoder, attention, recurrent):
    config = SMALL.replace(encoder=encoder, attention=attention, recurrent=recurrent)
    torch.manual_seed(0)
    obs = observation((3, 4)) if recurrent else observation((4,))  # recurrent: a padded (T, trajectories) batch
    kwargs = {}
    if recurrent:
        kwargs = {"masks": torch.ones(3, 4, dtype=torch.bool), "hidden_state": torch.randn(1, 4, 8)}
    actor, critic = build(config, obs, "actor"), build(config, obs, "critic")
    actions = actor(obs, stochastic_output=True, **kwargs).detach()
    loss = actor.get_output_log_prob(actions + 0.1).sum() + critic(obs, **kwargs).sum()
    loss.backward()
    for model in (actor, critic):
        for name, parameter in model.named_parameters():
            assert parameter.grad is not None, name
            assert torch.isfinite(parameter.grad).all() and parameter.grad.abs().sum() > 0, name


@pytest.mark.parametrize("z_dyn", [True, False])
def test_gru_reads_z_fused_z_dyn_previous_action_and_reward(z_dyn):
    """§3.5.3: the GRU input is [z_fused, z_dyn, a_{t-1}, r_{t-1}]; a_{t-1} is ego[7:9] (the core's previous
    action), r_{t-1} the previous_reward group (normalisation off, so the raw values must appear)."""
    config = SMALL.replace(recurrent=True, z_dyn=z_dyn, obs_normalization=False)
    obs = observation((4,), seed=5)
    actor = build(config, obs, "actor")
    seen = []
    actor.rnn.register_forward_pre_hook(lambda module, args: seen.append(args[0]))
    with torch.no_grad():
        actor(obs)
    fused = config.d_model + config.state_hidden[-1]
    tail = seen[0][:, fused:]
    expected = [obs["z_dyn"]] if z_dyn else []
    torch.testing.assert_close(tail, torch.cat([*expected, obs["ego"][:, 7:9], obs["previous_reward"]], dim=-1))


@pytest.mark.parametrize("carry_context", [False, True])
@pytest.mark.parametrize("encoder", ["ggt", "gnn"])
def test_recurrent_update_replays_the_rollout(encoder, carry_context):
    """rsl-rl's recurrent path: the storage splits the rollout at dones, pads the trajectories and replays each
    from the hidden state stored at its start; the model must give what it gave step by step during the rollout,
    also when it keeps its context across episode ends (the RL² hook)."""
    config = SMALL.replace(encoder=encoder, recurrent=True)
    steps, envs = 6, 3
    obs = observation((steps, envs), seed=1)
    dones = torch.zeros(steps, envs, dtype=torch.long)
    dones[1, 0] = dones[3, 0] = dones[2, 2] = 1
    torch.manual_seed(0)
    actor = build(config, obs[0], "actor")
    actor.carry_context = carry_context
    storage = RolloutStorage("rl", envs, steps, obs[0], [2])
    rollout = []
    with torch.no_grad():
        for t in range(steps):
            transition = RolloutStorage.Transition()
            transition.hidden_states = (actor.get_hidden_state(), None)
            transition.actions = actor(obs[t])
            rollout.append(transition.actions)
            transition.values, transition.actions_log_prob = torch.zeros(envs, 1), torch.zeros(envs)
            transition.distribution_params = (transition.actions,)
            transition.observations, transition.rewards, transition.dones = obs[t], torch.zeros(envs), dones[t]
            storage.add_transition(transition)
            actor.reset(dones[t])
        batch = next(storage.recurrent_mini_batch_generator(num_mini_batches=1, num_epochs=1))
        replay = actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0])
    torch.testing.assert_close(replay, torch.stack(rollout), atol=1e-5, rtol=0)
    if not carry_context:  # after env 0's first episode ends its fresh context differs from a carried one
        carried = build(config, obs[0], "actor")
        carried.load_state_dict(actor.state_dict())
        carried.carry_context = True
        with torch.no_grad():
            outputs = []
            for t in range(steps):
                outputs.append(carried(obs[t]))
                carried.reset(dones[t])
        assert not torch.allclose(outputs[2][0], rollout[2][0])
        carried.reset_context(torch.tensor([True, False, False]))
        assert (carried.get_hidden_state()[:, 0] == 0).all() and (carried.get_hidden_state()[:, 1] != 0).any()


@pytest.mark.parametrize("encoder", ["ggt", "gnn", "mlp"])
def test_attention_weights_are_recorded_per_decision(encoder):
    config = SMALL.replace(encoder=encoder)
    obs = observation((4,), seed=2)
    actor = build(config, obs, "actor")
    actor.record_attention = True
    with torch.no_grad():
        actor(obs)
    if encoder == "mlp":
        assert actor.last_attention is None and actor.attention(obs) is None
        return
    heads = config.num_heads if encoder == "ggt" else 1
    assert [tuple(w.shape) for w in actor.last_attention] == [(4, heads, N, N)] * config.num_layers
    allowed = (obs["adjacency"] & obs["entity_mask"].unsqueeze(-1) & obs["entity_mask"].unsqueeze(-2)).unsqueeze(1)
    for weights, again in zip(actor.last_attention, actor.attention(obs)):
        torch.testing.assert_close(weights, again)
        if encoder == "ggt":
            assert (weights[~(allowed | torch.eye(N, dtype=torch.bool)).expand_as(weights)] == 0).all()
            torch.testing.assert_close(weights.sum(-1), torch.ones(4, heads, N))
        else:  # learned edge weights on the TRG edges only, no self-loops
            assert (weights[~(allowed & ~torch.eye(N, dtype=torch.bool)).expand_as(weights)] == 0).all()


def test_previous_reward_env_adds_r_t_minus_1():
    env = RslRlVecEnv(task_config("open_ocean", time_limit_s=0.3), num_envs=2, seed=0)
    wrapped, carrying = PreviousRewardEnv(env), PreviousRewardEnv(env, carry_across_episodes=True)
    assert (wrapped.get_observations()["previous_reward"] == 0).all()
    for _ in range(3):  # the third step ends both episodes (0.3 s)
        obs, rewards, dones, _ = wrapped.step(torch.full((2, 2), 0.5))
        carrying.previous_reward = rewards.reshape(-1, 1).clone()
        expected = torch.where(dones.bool(), 0.0, rewards).reshape(-1, 1)
        torch.testing.assert_close(obs["previous_reward"], expected)
    assert dones.all() and (obs["previous_reward"] == 0).all()
    assert "previous_reward" not in env.get_observations().keys()  # the wrapped env's TensorDict is untouched
    assert wrapped.core is env.core and wrapped.episode_length_buf is env.episode_length_buf


def train_cfg(config: ModelConfig) -> dict:
    return {"num_steps_per_env": 6, "save_interval": 50, "obs_groups": config.obs_groups(),
            "actor": config.actor_cfg(), "critic": config.critic_cfg(),
            "algorithm": {"class_name": "PPO", "num_learning_epochs": 1, "num_mini_batches": 2,
                          "learning_rate": 1e-3, "schedule": "fixed"}}


@pytest.mark.parametrize("recurrent", [False, True])
@pytest.mark.parametrize("encoder, attention", VARIANTS)
def test_on_policy_runner_runs_two_iterations(encoder, attention, recurrent, tmp_path):
    """rsl-rl's own OnPolicyRunner and PPO with our models on the real env (episodes of 8 steps end inside the
    second 6-step rollout, so recurrent updates see split, padded trajectories)."""
    config = SMALL.replace(encoder=encoder, attention=attention, recurrent=recurrent)
    env = RslRlVecEnv(task_config("open_ocean", time_limit_s=0.8), num_envs=4, seed=0)
    env = PreviousRewardEnv(env) if recurrent else env
    log_dir = str(tmp_path) if (encoder, attention, recurrent) == ("ggt", "trg", True) else None
    torch.manual_seed(0)
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the models
        runner = OnPolicyRunner(env, train_cfg(config), log_dir=log_dir, device="cpu")
        before = copy.deepcopy(runner.alg.actor.state_dict())
        runner.learn(num_learning_iterations=2)
    assert runner.current_learning_iteration == 1 and runner.alg.actor.is_recurrent == recurrent
    assert runner.alg.storage.dones.any()
    after = runner.alg.actor.state_dict()
    assert any(not torch.equal(before[k], after[k]) for k in before), "PPO did not update the actor"
    policy = runner.get_inference_policy()
    obs = env.get_observations()
    with torch.inference_mode():
        actions = policy(obs)
    assert actions.shape == (4, 2) and torch.isfinite(actions).all()
    if log_dir is not None:  # the checkpoint restores the same policy
        with contextlib.redirect_stdout(io.StringIO()):
            restored = OnPolicyRunner(env, train_cfg(config), log_dir=None, device="cpu")
        restored.load(str(tmp_path / "model_1.pt"))
        with torch.inference_mode():
            policy.reset()
            fresh = restored.get_inference_policy()
            fresh.reset()
            torch.testing.assert_close(fresh(obs), policy(obs))


def test_onnx_export_gives_the_model_s_actions_and_hidden_state(tmp_path):
    """The export wrapper (what OnPolicyRunner.export_policy_to_onnx calls) run by onnx's reference evaluator
    against the model's own recurrent rollout step (onnxruntime is not installed here)."""
    onnx = pytest.importorskip("onnx")
    from onnx.reference import ReferenceEvaluator

    config = SMALL.replace(recurrent=True)
    obs = observation((1,), seed=3)
    actor = build(config, obs, "actor").eval()
    wrapper = actor.as_onnx().eval()
    path = str(tmp_path / "policy.onnx")
    with contextlib.redirect_stdout(io.StringIO()):
        torch.onnx.export(wrapper, wrapper.get_dummy_inputs(), path, export_params=True, opset_version=18,
                          input_names=wrapper.input_names, output_names=wrapper.output_names)
    h = torch.randn(1, 1, config.rnn_hidden_dim, generator=torch.Generator().manual_seed(4))
    feeds = {name: obs[name].numpy() for name in wrapper.input_names if name != "h_in"} | {"h_in": h.numpy()}
    actions, h_out = ReferenceEvaluator(onnx.load(path)).run(None, feeds)
    with torch.no_grad():
        actor.reset(hidden_state=h.clone())
        expected = actor(obs)
    torch.testing.assert_close(torch.from_numpy(actions), expected, atol=1e-5, rtol=0)
    torch.testing.assert_close(torch.from_numpy(h_out), actor.get_hidden_state(), atol=1e-5, rtol=0)
    assert wrapper.input_names == ["ego", "task", "z_dyn", "previous_reward", "entities", "entity_mask", "adjacency",
                                   "h_in"]
