"""Controllers a user can run from the command line, by name: ``make_controller(name)(env) -> controller``.

* ``baseline``: LOS guidance with COLREGs-aware velocity-obstacle avoidance (:mod:`usv_mj.control`).
* ``straight``: holds [δ, τ] = [0, 0.8] (no guidance, no avoidance): the null controller of the shield studies.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def _baseline(env) -> Callable:
    from usv_mj.control import BaselineController

    return BaselineController()


def _straight(env) -> Callable:
    action = np.tile([0.0, 0.8], (env.num_envs, 1))
    return lambda env: action


CONTROLLERS: dict[str, Callable] = {"baseline": _baseline, "straight": _straight}


def make_controller(name: str) -> Callable:
    """The factory ``factory(env) -> controller`` of a named controller."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; available controllers: {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name]
