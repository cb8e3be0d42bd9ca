"""The agent's architecture as one frozen, validated config, and its rsl-rl 5.5.1 model configs.

GGT-TPPO (paper §3.4.2-3.4.4, §3.5.3) with the switches of the comparison and ablation tables: the scene
``encoder`` (``ggt`` Graph-Gated Transformer, ``mlp`` flat MLP as the paper's "PPO (Flat)", ``gnn`` message
passing as a stand-in for GNN-COLREGs), the ``attention`` graph (``trg`` the Tactical Relational Graph, ``full``
all valid tokens to all), ``z_dyn`` on or off, ``d_model``, and an optional GRU context (RL², §3.5.3).

:meth:`ModelConfig.actor_cfg`, :meth:`ModelConfig.critic_cfg` and :meth:`ModelConfig.obs_groups` give the
``"actor"``, ``"critic"`` and ``"obs_groups"`` entries of an rsl-rl ``OnPolicyRunner`` train config; rsl-rl then
builds :class:`training.models.AgentModel` by ``class_name`` with the config's fields as keyword arguments.
"""

from __future__ import annotations

import dataclasses
import math

from usv_mj.validation import check_bool, check_choice, check_range

ENCODERS = ("ggt", "mlp", "gnn")
ATTENTION_GRAPHS = ("trg", "full")
ACTIVATIONS = ("elu", "selu", "relu", "lrelu", "tanh", "gelu", "swish", "mish")  # names rsl-rl resolves

MODEL_CLASS = "training.models:AgentModel"
DISTRIBUTION_CLASS = "training.distribution:BoundedGaussianDistribution"

STATE_GROUPS = ("ego", "task")
"""Own-ship and task groups (:mod:`usv_mj.tasks.observations`), the input of MLP_state with ``z_dyn``."""
SCENE_GROUPS = ("entities", "entity_mask", "adjacency")
"""Entity tokens, their validity and the TRG adjacency."""
ZDYN_GROUP = "z_dyn"
PREVIOUS_REWARD_GROUP = "previous_reward"
"""r_{t-1}, added by :class:`training.context.PreviousRewardEnv` (the core's observation has no reward)."""

_STD_FIELDS = ("init_std", "std_min", "std_max")


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """GGT-TPPO and its variants (paper §3.4.4; defaults are the paper's where it gives them)."""

    encoder: str = "ggt"
    """Scene encoder: ``ggt`` (§3.4.2), ``mlp`` (flat MLP on the padded tokens) or ``gnn`` (learned edge weights)."""
    attention: str = "trg"
    """Graph the ``ggt`` and ``gnn`` encoders pass information along: ``trg`` (the adjacency, bias 0 / -inf) or
    ``full`` (every valid token to every valid token, the ablation "attention without graph gating"); ignored by
    ``mlp``."""
    d_model: int = 128
    """Token width d_model (§3.4.4: 128; 64 for the faster variant); a multiple of ``num_heads``."""
    num_layers: int = 2
    """Transformer (or message-passing) layers L (§3.4.4: 2)."""
    num_heads: int = 4
    """Attention heads per layer (§3.4.4: 4)."""
    d_ff: int = 512
    """Feed-forward width of each transformer layer (§3.4.4: 512)."""
    norm_first: bool = True
    """Pre-LN transformer layers (LayerNorm before attention and feed-forward, a final LayerNorm after the stack);
    ``False``: post-LN as in Vaswani et al. (2017). §3.4.4 says only "layer normalization and residual
    connections"."""
    obs_hidden: int = 64
    """Hidden width of MLP_obs, the entity-token embedding 16 -> 64 -> d_model (§3.4.4)."""
    state_hidden: tuple[int, ...] = (128, 128)
    """Widths of MLP_state over ego, task (and z_dyn) (§3.4.4: 2 x 128); the last one is the size of z_state."""
    flat_hidden: int = 256
    """Hidden width of the ``mlp`` encoder (padded tokens flattened -> flat_hidden -> d_model)."""
    hidden_dims: tuple[int, ...] = (256, 256, 256)
    """Widths of the actor and critic heads (§3.4.4: 3 x 256); rsl-rl's name for them."""
    activation: str = "elu"
    """Activation of every MLP (rsl-rl's names); the transformer feed-forward uses ReLU (Vaswani et al.)."""
    z_dyn: bool = True
    """Feed the dynamics vector z_dyn (§3.5.2) to MLP_state, the GRU and the heads; ``False`` for the ablation."""
    recurrent: bool = False
    """A GRU after the fusion (RL² context, §3.5.3), on rsl-rl's recurrent path."""
    rnn_hidden_dim: int = 128
    """GRU hidden size (the paper gives none)."""
    previous_reward: bool = True
    """Feed r_{t-1} to the GRU (§3.5.3) from the ``previous_reward`` group of
    :class:`training.context.PreviousRewardEnv`; only with ``recurrent``. a_{t-1} is always fed: it is the last
    two ``ego`` features."""
    obs_normalization: bool = True
    """Running mean / std normalisation (rsl-rl's ``EmpiricalNormalization``) of the 1-D groups (ego, task, z_dyn,
    previous_reward); entity features are scaled by the observation itself (1 km, 100 m, top speed)."""
    init_std: float = 0.5
    """Initial action standard deviation of the Gaussian actor (actions in [-1, 1])."""
    std_min: float = 0.05
    """Lower bound of the actor's std."""
    std_max: float = 1.0
    """Upper bound of the actor's std (the std cap)."""

    def __post_init__(self) -> None:
        owner = "ModelConfig"
        check_choice(owner, "encoder", self.encoder, ENCODERS)
        check_choice(owner, "attention", self.attention, ATTENTION_GRAPHS)
        check_choice(owner, "activation", self.activation, ACTIVATIONS)
        check_range(owner, "num_heads", self.num_heads, 1, 64, integer=True)
        check_range(owner, "d_model", self.d_model, 1, 4096, integer=True)
        if self.d_model % self.num_heads:
            raise ValueError(f"ModelConfig.d_model = {self.d_model} must be a multiple of num_heads = "
                             f"{self.num_heads} (each head gets d_model / num_heads features)")
        for name in ("num_layers", "d_ff", "obs_hidden", "flat_hidden", "rnn_hidden_dim"):
            check_range(owner, name, getattr(self, name), 1, 1 << 16, integer=True)
        for name in ("state_hidden", "hidden_dims"):
            widths = getattr(self, name)
            if not isinstance(widths, tuple) or not widths:
                raise ValueError(f"ModelConfig.{name} must be a non-empty tuple of widths, got {widths!r}")
            for width in widths:
                check_range(owner, name, width, 1, 1 << 16, integer=True)
        for name in ("norm_first", "z_dyn", "recurrent", "previous_reward", "obs_normalization"):
            check_bool(owner, name, getattr(self, name))
        check_range(owner, "std_min", self.std_min, 0.0, math.inf, low_open=True)
        check_range(owner, "std_max", self.std_max, self.std_min, math.inf, low_open=True)
        check_range(owner, "init_std", self.init_std, self.std_min, self.std_max, low_open=True, high_open=True)

    @classmethod
    def from_model_kwargs(cls, **kwargs) -> ModelConfig:
        """The config from the keyword arguments rsl-rl passes to the model (lists back to tuples)."""
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in kwargs.items()})

    def replace(self, **changes) -> ModelConfig:
        return dataclasses.replace(self, **changes)

    def model_kwargs(self) -> dict:
        """The fields rsl-rl passes to :class:`training.models.AgentModel` (all but the std, which goes to the
        distribution config), as plain lists and scalars so the logger can store them."""
        return {f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v
                for f in dataclasses.fields(self) if f.name not in _STD_FIELDS}

    def actor_cfg(self) -> dict:
        """The ``"actor"`` entry of an rsl-rl train config: the model and its bounded Gaussian."""
        return {"class_name": MODEL_CLASS, **self.model_kwargs(),
                "distribution_cfg": {"class_name": DISTRIBUTION_CLASS, "init_std": self.init_std,
                                     "std_range": [self.std_min, self.std_max]}}

    def critic_cfg(self) -> dict:
        """The ``"critic"`` entry of an rsl-rl train config: the same architecture, its own weights, one value."""
        return {"class_name": MODEL_CLASS, **self.model_kwargs()}

    def input_groups(self) -> list[str]:
        """The observation groups the model reads."""
        groups = [*STATE_GROUPS, *SCENE_GROUPS]
        if self.z_dyn:
            groups.append(ZDYN_GROUP)
        if self.recurrent and self.previous_reward:
            groups.append(PREVIOUS_REWARD_GROUP)
        return groups

    def obs_groups(self) -> dict[str, list[str]]:
        """The ``"obs_groups"`` entry: actor and critic read the same groups (no privileged critic yet)."""
        return {"actor": self.input_groups(), "critic": self.input_groups()}
