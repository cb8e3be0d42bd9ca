"""The RL adapters' action contract: a policy's raw actions are clipped to the box, and every clip is counted.

Policies with Gaussian heads (rsl-rl's PPO, most Gymnasium agents) sample outside the action box by design; the
adapters clip [δ, τ] to [-1, 1] before the core (:meth:`usv_mj.tasks.core.MaritimeEnv.step`, which refuses
anything outside) and report which envs were clipped, so that a policy that lives on the bounds shows up in the
logs instead of being silently saturated. A wrong shape or a non-finite action is a bug, never clipped.
"""

from __future__ import annotations

import numpy as np


def clip_actions(owner: str, actions, num_envs: int) -> tuple[np.ndarray, np.ndarray]:
    """``(clip(actions, -1, 1), clipped)`` for actions of shape (B, 2); ``clipped`` (B,) bool marks the envs changed.

    Raises:
        ValueError: on a shape other than (``num_envs``, 2) or a NaN / inf entry, naming ``owner``.
    """
    actions = np.asarray(actions, dtype=np.float64)
    if actions.shape != (num_envs, 2):
        raise ValueError(f"{owner}: actions must have shape (B, 2) = ({num_envs}, 2), got {actions.shape}")
    if not np.isfinite(actions).all():
        env = int(np.argwhere(~np.isfinite(actions))[0, 0])
        raise ValueError(f"{owner}: the action of env {env} is NaN or inf; expected [delta, tau] in [-1, 1]")
    clipped = (np.abs(actions) > 1.0).any(axis=1)
    return np.clip(actions, -1.0, 1.0), clipped
