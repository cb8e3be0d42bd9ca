"""The checkpoint format of ``usv-mj train``: rsl-rl's ``OnPolicyRunner.save`` layout plus what rebuilds the models.

A checkpoint is one ``torch.save`` dict::

    actor_state_dict      AgentModel actor (its observation normaliser included)
    critic_state_dict     AgentModel critic (normaliser statistics from the visited states; not trained by DAgger)
    iter                  rounds (DAgger) or iterations (PPO) done
    infos                 {"format", "method", "model": ModelConfig fields, "obs_groups", "task", "task_overrides",
                           "round", ...}: what :func:`build_models` needs, and the run's settings
    dagger_optimizer_state_dict   the imitation optimiser (actor parameters only), to resume DAgger

rsl-rl's ``OnPolicyRunner.load(path, load_cfg={"actor": True, "critic": True, "iteration": False})`` reads it into
a runner built from the same :class:`training.model_config.ModelConfig` (``actor_cfg``, ``critic_cfg``,
``obs_groups``): the key ``optimizer_state_dict`` (PPO's optimiser, over actor and critic) is absent, so
``load_cfg`` must leave the optimiser out; PPO then starts its own.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch
from tensordict import TensorDict

from training.model_config import ModelConfig
from training.models import AgentModel
from usv_mj.runs import protected

FORMAT = "usv-mj-agent/1"
"""``infos["format"]`` of the checkpoints this module writes."""
KEYS = ("actor_state_dict", "critic_state_dict", "iter", "infos")


def build_models(infos: dict, obs: TensorDict) -> tuple[AgentModel, AgentModel]:
    """A fresh actor (2 actions, bounded Gaussian) and critic (1 value) of the config in ``infos["model"]``, shaped
    by the observation ``obs`` (the groups of :meth:`ModelConfig.obs_groups`)."""
    config = ModelConfig.from_model_kwargs(**infos["model"])
    groups = config.obs_groups()
    actor_cfg, critic_cfg = config.actor_cfg(), config.critic_cfg()
    actor_cfg.pop("class_name"), critic_cfg.pop("class_name")
    return (AgentModel(obs, groups, "actor", 2, **actor_cfg), AgentModel(obs, groups, "critic", 1, **critic_cfg))


def model_infos(config: ModelConfig) -> dict:
    """``infos["model"]``: every :class:`ModelConfig` field, as plain lists and scalars."""
    return {**config.model_kwargs(), "init_std": config.init_std, "std_min": config.std_min,
            "std_max": config.std_max}


def write_checkpoint(path: str | Path, actor: AgentModel, critic: AgentModel, iteration: int, infos: dict,
                     **extra) -> None:
    """Write a checkpoint atomically (a temporary file, then a rename), not cut by SIGINT / SIGTERM."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.tmp")
    payload = {"actor_state_dict": actor.state_dict(), "critic_state_dict": critic.state_dict(),
               "iter": int(iteration), "infos": {"format": FORMAT, **infos}, **extra}
    with protected():
        torch.save(payload, temporary)
        os.replace(temporary, path)


def read_checkpoint(path: str | Path) -> dict:
    """The checkpoint at ``path``, checked: a ``ValueError`` of one line says what is wrong with it."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"policy checkpoint {str(path)!r}: " + ("is a folder, not a file" if path.is_dir()
                                                                  else "no such file"))
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # any unpickling failure means the same: not a checkpoint
        raise ValueError(f"policy checkpoint {str(path)!r} is not a torch checkpoint ({type(error).__name__}: "
                         f"{str(error).splitlines()[0] if str(error) else ''})") from None
    if not isinstance(checkpoint, dict) or any(k not in checkpoint for k in KEYS):
        have = sorted(checkpoint) if isinstance(checkpoint, dict) else type(checkpoint).__name__
        missing = [k for k in KEYS if not isinstance(checkpoint, dict) or k not in checkpoint]
        raise ValueError(f"policy checkpoint {str(path)!r} lacks {missing} (has {have}); give a file written by "
                         f"usv-mj train (checkpoints/round_*.pt or model.pt)")
    infos = checkpoint["infos"]
    if not isinstance(infos, dict) or infos.get("format") != FORMAT or "model" not in infos:
        raise ValueError(f"policy checkpoint {str(path)!r} is not in the {FORMAT} format of usv-mj train "
                         f"(infos.format = {infos.get('format') if isinstance(infos, dict) else None!r})")
    try:
        ModelConfig.from_model_kwargs(**infos["model"])
    except (TypeError, ValueError) as error:
        raise ValueError(f"policy checkpoint {str(path)!r}: its model config is invalid ({error})") from None
    return checkpoint


def load_actor(checkpoint: dict, obs: TensorDict, path: str | Path = "") -> AgentModel:
    """The checkpoint's actor for observations shaped like ``obs``; a ``ValueError`` if the weights do not fit
    (e.g. a flat ``mlp`` policy on a task with another number of entity slots)."""
    infos = checkpoint["infos"]
    slots, trained = obs["entities"].shape[-2], infos.get("entity_slots")
    if infos["model"].get("encoder") == "mlp" and trained is not None and trained != slots:
        raise ValueError(f"policy checkpoint {str(path)!r} is a flat mlp policy of {trained} entity slots (trained on "
                         f"{infos.get('task')!r}); this task has {slots}: run it on a task with {trained} slots")
    actor, _ = build_models(infos, obs)
    try:
        actor.load_state_dict(checkpoint["actor_state_dict"])
    except RuntimeError as error:
        lines = [line.strip() for line in str(error).splitlines() if line.strip()]
        raise ValueError(f"policy checkpoint {str(path)!r} does not fit this task's observation (trained on "
                         f"{infos.get('task')!r}): {'; '.join(lines[1:3]) or lines[0]}") from None
    return actor
