"""Controllers a user can run from the command line, by name: ``make_controller(name)(env) -> controller``.

* ``baseline``: LOS guidance with COLREGs-aware velocity-obstacle avoidance (:mod:`usv_mj.control`).
* ``straight``: holds [δ, τ] = [0, 0.8] (no guidance, no avoidance): the null controller of the shield studies.
* ``policy:PATH``: a trained agent, the checkpoint ``PATH`` that ``usv-mj train`` wrote (``model.pt`` or
  ``checkpoints/round_K.pt``): the actor's mean action, deterministic (:mod:`training.policy`, imported only
  when a policy is named, so the simulation library does not need the training package otherwise).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np

POLICY_PREFIX = "policy:"
"""``policy:PATH`` names a trained agent's checkpoint."""


def _baseline(env) -> Callable:
    from usv_mj.control import BaselineController

    return BaselineController()


def _straight(env) -> Callable:
    action = np.tile([0.0, 0.8], (env.num_envs, 1))
    return lambda env: action


CONTROLLERS: dict[str, Callable] = {"baseline": _baseline, "straight": _straight}


def make_controller(name: str) -> Callable:
    """The factory ``factory(env) -> controller`` of a named controller, or of ``policy:PATH`` (the checkpoint is
    read and checked now: a ``ValueError`` of one line if it is missing or not a ``usv-mj train`` checkpoint)."""
    if isinstance(name, str) and name.startswith(POLICY_PREFIX):
        path = name[len(POLICY_PREFIX):]
        if not path:
            raise ValueError(f"controller {name!r}: give the checkpoint after '{POLICY_PREFIX}', e.g. "
                             f"{POLICY_PREFIX}runs/train-x/model.pt")
        from training.policy import policy_factory

        return policy_factory(path)
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; available controllers: {', '.join(CONTROLLERS)}, "
                         f"{POLICY_PREFIX}PATH")
    return CONTROLLERS[name]


def controller_argument(text: str) -> str:
    """An ``argparse`` type for ``--controller``: a name of :data:`CONTROLLERS` or ``policy:PATH`` with an existing
    file (its content is checked by :func:`make_controller`)."""
    if text in CONTROLLERS:
        return text
    if text.startswith(POLICY_PREFIX):
        from pathlib import Path

        path = Path(text[len(POLICY_PREFIX):])
        if not text[len(POLICY_PREFIX):]:
            raise argparse.ArgumentTypeError(f"give the checkpoint after '{POLICY_PREFIX}', e.g. "
                                             f"{POLICY_PREFIX}runs/train-x/model.pt")
        if not path.is_file():
            raise argparse.ArgumentTypeError(f"{text!r}: " + (f"{str(path)!r} is a folder, not a checkpoint file"
                                                              if path.is_dir() else f"no file {str(path)!r}"))
        return text
    raise argparse.ArgumentTypeError(f"unknown controller {text!r}; choose from {', '.join(CONTROLLERS)} or "
                                     f"{POLICY_PREFIX}PATH")


CONTROLLER_METAVAR = "{" + ",".join(sorted(CONTROLLERS)) + f",{POLICY_PREFIX}PATH}}"
"""How ``--help`` shows ``--controller``."""
