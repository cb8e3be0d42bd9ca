"""training package of usv-mj: the GGT-TPPO agent (paper §3.4.2-3.4.4, §3.5.3) as rsl-rl 5.5.1 models.

* :mod:`training.model_config`: :class:`ModelConfig`, the architecture and its variants, and the rsl-rl
  ``actor`` / ``critic`` / ``obs_groups`` config entries.
* :mod:`training.attention`: explicit graph-gated multi-head attention and the transformer encoder.
* :mod:`training.encoders`: the Graph-Gated Transformer, flat-MLP and message-passing scene encoders.
* :mod:`training.models`: :class:`AgentModel`, the actor / critic rsl-rl builds by ``class_name``.
* :mod:`training.distribution`: the Gaussian with a bounded learned std.
* :mod:`training.context`: :class:`PreviousRewardEnv`, r_{t-1} as an observation group for the GRU.
* :mod:`training.dagger`: batched DAgger from the classical expert (Stage 1 imitation, §3.1.1).
* :mod:`training.checkpoint`: the checkpoint format of ``usv-mj train`` (rsl-rl's layout).
* :mod:`training.policy`: a checkpoint as a controller ``factory(env) -> controller(env) -> (B, 2)``.

See docs/agent.md.
"""

from training.context import PreviousRewardEnv
from training.model_config import ModelConfig

__all__ = ["ModelConfig", "PreviousRewardEnv"]
