"""GGT-TPPO's actor and critic as an rsl-rl 5.5.1 model (paper §3.4.2-3.4.4, §3.5.3), plugged in by ``class_name``.

One class, :class:`AgentModel`, serves as actor (``output_dim`` = 2 actions, a bounded Gaussian) and as critic
(``output_dim`` = 1): rsl-rl's ``PPO.construct_algorithm`` builds each from its own cfg, so actor and critic have
their own encoder and weights (π_φ and V_ψ of §3.5.3; sharing one would put the same parameters twice into
PPO's optimizer and gradient clipping). Per decision::

    x = normalise([ego, task, z_dyn, r_{t-1}])                       (rsl-rl EmpiricalNormalization)
    z_state = MLP_state([ego, task, z_dyn])                          (2 x 128)
    c_env, attention = encoder(z_state, entities, entity_mask, adjacency)    (training.encoders)
    z_fused = [c_env, z_state]                                       (h_scene with the own state, §3.4.3)
    h_t = GRU([z_fused, z_dyn, a_{t-1}, r_{t-1}], h_{t-1})          (only if recurrent, §3.5.3)
    head([z_fused, z_dyn, h_t])  -> action mean or value             (3 x 256)

a_{t-1} is the previous action [δ, τ] the core puts in the last two ``ego`` features; r_{t-1} is the
``previous_reward`` group of :class:`training.context.PreviousRewardEnv`. Recurrent models follow rsl-rl's
recurrent path: the GRU keeps its hidden state during rollouts, rsl-rl resets the envs that are done, and
updates run over padded trajectories with masks.

Hooks for later stages:

* meta-adaptation (RL², §3.5.3): set :attr:`AgentModel.carry_context` on actor and critic to keep the hidden
  state across episode ends (rsl-rl's ``reset(dones)`` is then ignored); :meth:`AgentModel.reset_context` zeros
  chosen envs whenever a new task begins. rsl-rl's update replays each trajectory from the hidden state stored
  at its first step, so the carried state is also what the update sees.
* rendering (paper Fig. 12): with :attr:`AgentModel.record_attention` set, every forward stores the encoder's
  weights in :attr:`AgentModel.last_attention`; :meth:`AgentModel.attention` computes them for one observation.
"""

from __future__ import annotations

import copy

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import RNN, HiddenState
from rsl_rl.utils import resolve_nn_activation, unpad_trajectories
from tensordict import TensorDict

from training.encoders import make_encoder
from training.model_config import PREVIOUS_REWARD_GROUP, SCENE_GROUPS, STATE_GROUPS, ZDYN_GROUP, ModelConfig

PREVIOUS_ACTION = slice(7, 9)
"""Where a_{t-1} = [δ, τ] sits in the ``ego`` features (:mod:`usv_mj.tasks.observations`)."""


def _dense(input_dim: int, widths: tuple[int, ...], activation: str) -> nn.Sequential:
    """Linear + activation per width (MLP_state: every layer activated)."""
    layers: list[nn.Module] = []
    for width in widths:
        layers += [nn.Linear(input_dim, width), resolve_nn_activation(activation)]
        input_dim = width
    return nn.Sequential(*layers)


class AgentModel(MLPModel):
    """GGT-TPPO actor or critic (module docstring) for rsl-rl's PPO; keyword arguments are :class:`ModelConfig`'s
    fields (see :meth:`ModelConfig.actor_cfg`).

    Args:
        obs: An observation TensorDict (shapes are read from it).
        obs_groups: rsl-rl's observation sets; ``obs_groups[obs_set]`` must list :meth:`ModelConfig.input_groups`
            (other groups it lists are ignored).
        obs_set: ``"actor"`` or ``"critic"``.
        output_dim: Head outputs (actions, or 1 value).
        hidden_dims, activation, obs_normalization: The heads and normalisation (:class:`ModelConfig`).
        distribution_cfg: The actor's distribution (``None`` for the critic).
        **architecture: The other :class:`ModelConfig` fields.
    """

    is_recurrent: bool = False
    """Set per instance from ``recurrent``; rsl-rl's PPO reads it to pick the recurrent mini-batch path."""

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 hidden_dims: tuple[int, ...] | list[int] = (256, 256, 256), activation: str = "elu",
                 obs_normalization: bool = True, distribution_cfg: dict | None = None, **architecture) -> None:
        self.config = ModelConfig.from_model_kwargs(hidden_dims=hidden_dims, activation=activation,
                                                    obs_normalization=obs_normalization, **architecture)
        self._check_observation(obs, obs_groups, obs_set)
        config = self.config
        self._state_dim = sum(obs[g].shape[-1] for g in (*STATE_GROUPS, *([ZDYN_GROUP] if config.z_dyn else [])))
        self._zdyn_dim = obs[ZDYN_GROUP].shape[-1] if config.z_dyn else 0
        self._reward_dim = 1 if config.recurrent and config.previous_reward else 0
        self._fused_dim = config.d_model + config.state_hidden[-1]
        super().__init__(obs, obs_groups, obs_set, output_dim, list(config.hidden_dims), activation,
                         obs_normalization, distribution_cfg)
        self.is_recurrent = config.recurrent
        self.carry_context = False
        """Keep the GRU state of envs whose episode ended (RL² across the episodes of one task)."""
        self.record_attention = False
        """Store the encoder's weights of every forward in :attr:`last_attention`."""
        self.last_attention: list[torch.Tensor] | None = None
        """Per layer, (..., H, N, N) attention (``ggt``) or (..., 1, N, N) edge weights (``gnn``); ``None`` for
        ``mlp`` or before a recorded forward. Row = query / receiver token, column = key / sender."""
        lead = len(obs.batch_size)
        self._group_shapes = {g: (tuple(obs[g].shape[lead:]), obs[g].dtype) for g in (*self.obs_groups, *SCENE_GROUPS)}
        entities = obs[SCENE_GROUPS[0]]
        self.state_mlp = _dense(self._state_dim, config.state_hidden, activation)
        self.encoder = make_encoder(config, entities.shape[-2], entities.shape[-1], config.state_hidden[-1])
        if config.recurrent:
            rnn_input = self._fused_dim + self._zdyn_dim + 2 + self._reward_dim
            self.rnn = RNN(rnn_input, config.rnn_hidden_dim, 1, "gru")

    def _check_observation(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> None:
        needed = self.config.input_groups()
        listed = obs_groups[obs_set]
        missing = [g for g in needed if g not in listed]
        if missing:
            hint = (" (r_{t-1} comes from training.context.PreviousRewardEnv; or set previous_reward=False)"
                    if PREVIOUS_REWARD_GROUP in missing else "")
            raise ValueError(f"AgentModel ({obs_set}): obs_groups['{obs_set}'] = {listed} lacks {missing}; this "
                             f"config reads {needed} (ModelConfig.obs_groups() gives them){hint}")
        batch = obs.batch_size
        ranks = {g: 1 for g in (*STATE_GROUPS, ZDYN_GROUP, PREVIOUS_REWARD_GROUP)}
        ranks.update(entities=2, entity_mask=1, adjacency=2)
        for group in needed:
            shape = tuple(obs[group].shape[len(batch):])
            if len(shape) != ranks[group]:
                raise ValueError(f"AgentModel ({obs_set}): group '{group}' has per-env shape {shape}, expected "
                                 f"{ranks[group]} axes")
        n = obs["entities"].shape[-2]
        if obs["entity_mask"].shape[-1] != n or tuple(obs["adjacency"].shape[-2:]) != (n, n):
            raise ValueError(f"AgentModel ({obs_set}): entities have {n} slots but entity_mask is "
                             f"{tuple(obs['entity_mask'].shape)} and adjacency {tuple(obs['adjacency'].shape)}")
        if obs["ego"].shape[-1] < PREVIOUS_ACTION.stop:
            raise ValueError(f"AgentModel ({obs_set}): 'ego' has {obs['ego'].shape[-1]} features; a_(t-1) is read "
                             f"from features {PREVIOUS_ACTION.start}..{PREVIOUS_ACTION.stop - 1}")

    # rsl-rl MLPModel override points -----------------------------------------------------------------------------

    def _get_obs_dim(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> tuple[list[str], int]:
        """The 1-D groups, in a fixed order: they are concatenated, normalised and sliced in :meth:`get_latent`."""
        groups = [g for g in self.config.input_groups() if g not in SCENE_GROUPS]
        return groups, sum(obs[g].shape[-1] for g in groups)

    def _get_latent_dim(self) -> int:
        """Input width of the heads: z_fused, z_dyn and, if recurrent, h_t."""
        return self._fused_dim + self._zdyn_dim + (self.config.rnn_hidden_dim if self.config.recurrent else 0)

    def get_latent(self, obs: TensorDict, masks: torch.Tensor | None = None,
                   hidden_state: HiddenState = None) -> torch.Tensor:
        """The heads' input (module docstring). Rollout: obs (B, ...). Recurrent update: padded (T, n_traj, ...)
        with ``masks`` (T, n_traj) and the hidden state at each trajectory's start; returns unpadded (T, B, ...)."""
        flat = self.obs_normalizer(torch.cat([obs[g] for g in self.obs_groups], dim=-1))
        skip, rnn_input = self._features(flat, obs["entities"], obs["entity_mask"], obs["adjacency"])
        if rnn_input is None:
            return skip
        h = self.rnn(rnn_input, masks, hidden_state).squeeze(0)
        if masks is not None:
            skip = unpad_trajectories(skip, masks)
        return torch.cat([skip, h], dim=-1)

    def _features(self, flat: torch.Tensor, entities: torch.Tensor, entity_mask: torch.Tensor,
                  adjacency: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """From the normalised 1-D groups ``flat`` and the scene: [z_fused, z_dyn] and the GRU input (or None)."""
        z_state = self.state_mlp(flat[..., :self._state_dim])
        z_dyn = flat[..., self._state_dim - self._zdyn_dim:self._state_dim]
        z_fused = torch.cat([self._encode(z_state, entities, entity_mask, adjacency), z_state], dim=-1)
        skip = torch.cat([z_fused, z_dyn], dim=-1)
        if not self.config.recurrent:
            return skip, None
        rnn_input = [z_fused, z_dyn, flat[..., PREVIOUS_ACTION]]
        if self._reward_dim:
            rnn_input.append(flat[..., self._state_dim:self._state_dim + 1])
        return skip, torch.cat(rnn_input, dim=-1)

    def _encode(self, z_state: torch.Tensor, entities: torch.Tensor, entity_mask: torch.Tensor,
                adjacency: torch.Tensor) -> torch.Tensor:
        """The encoder over any leading axes (flattened for it), recording its weights if asked."""
        lead = list(z_state.shape[:-1])
        n = entities.shape[-2]
        c_env, weights = self.encoder(z_state.reshape(-1, z_state.shape[-1]),
                                      entities.reshape(-1, n, entities.shape[-1]), entity_mask.reshape(-1, n),
                                      adjacency.reshape(-1, n, n))
        if self.record_attention:
            self.last_attention = None if weights is None else [w.detach().reshape(lead + list(w.shape[1:]))
                                                                for w in weights]
        return c_env.reshape(lead + [c_env.shape[-1]])

    # recurrence --------------------------------------------------------------------------------------------------

    def reset(self, dones: torch.Tensor | None = None, hidden_state: HiddenState = None) -> None:
        """rsl-rl's reset: zero the state of done envs (not with :attr:`carry_context`), or set / clear all of it."""
        if not self.config.recurrent or (dones is not None and self.carry_context):
            return
        self.rnn.reset(dones, hidden_state)

    def reset_context(self, envs: torch.Tensor | None = None) -> None:
        """Zero the GRU state of ``envs`` (bool (B,) or indices; all if ``None``) whatever :attr:`carry_context`
        says: the start of a new task in meta-adaptation."""
        if not self.config.recurrent or self.rnn.hidden_state is None:
            return
        if envs is None:
            self.rnn.hidden_state = None
        else:
            self.rnn.hidden_state[..., envs, :] = 0.0

    def get_hidden_state(self) -> HiddenState:
        return self.rnn.hidden_state if self.config.recurrent else None

    def detach_hidden_state(self, dones: torch.Tensor | None = None) -> None:
        if self.config.recurrent:
            self.rnn.detach_hidden_state(dones)

    # introspection and export ------------------------------------------------------------------------------------

    @torch.no_grad()
    def attention(self, obs: TensorDict) -> list[torch.Tensor] | None:
        """The encoder's per-layer weights for ``obs`` (B, ...) without touching the GRU state: (B, H, N, N)
        attention for ``ggt``, (B, 1, N, N) edge weights for ``gnn``, ``None`` for ``mlp``."""
        flat = self.obs_normalizer(torch.cat([obs[g] for g in self.obs_groups], dim=-1))
        z_state = self.state_mlp(flat[..., :self._state_dim])
        _, weights = self.encoder(z_state, obs["entities"], obs["entity_mask"], obs["adjacency"])
        return weights

    def as_jit(self) -> nn.Module:
        raise NotImplementedError("AgentModel takes TensorDict groups (tokens, masks, adjacency); rsl-rl's "
                                  "TorchScript export flattens one 1-D 'obs' tensor, which cannot carry them. "
                                  "Use ONNX export (as_onnx, OnPolicyRunner.export_policy_to_onnx) instead.")

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        """The deterministic policy for ``OnPolicyRunner.export_policy_to_onnx``: one input per group
        (:attr:`onnx input_names <_OnnxAgentModel.input_names>`), batch 1, N slots fixed, plus ``h_in`` -> ``h_out``
        if recurrent."""
        return _OnnxAgentModel(self, verbose)


class _OnnxAgentModel(nn.Module):
    """Export wrapper: (1-D groups..., entities, entity_mask, adjacency[, h_in]) -> actions[, h_out]."""

    def __init__(self, model: AgentModel, verbose: bool) -> None:
        super().__init__()
        self.model = copy.deepcopy(model).cpu()
        self.model.record_attention = False
        self.verbose = verbose
        self.is_recurrent = model.config.recurrent
        self.deterministic_output = (model.distribution.as_deterministic_output_module()
                                     if model.distribution is not None else nn.Identity())
        self._groups = list(model._group_shapes)
        self._num_flat = len(model.obs_groups)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        model, k = self.model, self._num_flat
        flat = model.obs_normalizer(torch.cat(list(inputs[:k]), dim=-1))
        skip, rnn_input = model._features(flat, inputs[k], inputs[k + 1], inputs[k + 2])
        if rnn_input is None:
            return self.deterministic_output(model.mlp(skip))
        out, h = model.rnn.rnn(rnn_input.unsqueeze(0), inputs[k + 3])
        return self.deterministic_output(model.mlp(torch.cat([skip, out.squeeze(0)], dim=-1))), h

    def get_dummy_inputs(self) -> tuple[torch.Tensor, ...]:
        inputs = [torch.zeros(1, *shape, dtype=dtype) for shape, dtype in self.model._group_shapes.values()]
        if self.is_recurrent:
            inputs.append(torch.zeros(1, 1, self.model.config.rnn_hidden_dim))
        return tuple(inputs)

    @property
    def input_names(self) -> list[str]:
        return self._groups + (["h_in"] if self.is_recurrent else [])

    @property
    def output_names(self) -> list[str]:
        return ["actions"] + (["h_out"] if self.is_recurrent else [])
