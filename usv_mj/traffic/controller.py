"""Traffic vessels end to end: behaviour archetypes feeding the course and speed autopilot, batched over (B, V).

Typical use, the ego driven by a policy in slot 0::

    controller = TrafficController.from_world(world, archetype, aggressiveness, course, speed)
    for _ in range(steps):
        traffic_action, mask = controller(world.eta(), world.nu())       # or world.observe()
        action = np.where(mask[..., None], traffic_action, ego_action)   # ego_action: (B, V, 2)
        world.step(action=action)
"""

from __future__ import annotations

import numpy as np

from usv_mj.traffic.autopilot import Autopilot, AutopilotConfig, hull_max_speed
from usv_mj.traffic.behaviors import BehaviorConfig, TrafficBehavior


class TrafficController:
    """:class:`TrafficBehavior` (desired course and speed) followed by :class:`Autopilot` (actions [δ, τ]).

    Args:
        behavior: The archetypes of the vessel slots, (B, V).
        autopilot: An autopilot of the same (B, V) shape and control time step.
    """

    def __init__(self, behavior: TrafficBehavior, autopilot: Autopilot):
        if behavior.shape != autopilot.shape:
            raise ValueError(f"TrafficController: behaviour shape {behavior.shape} and autopilot shape "
                             f"{autopilot.shape} differ; both must be (B, V) of the same world")
        if not np.isclose(behavior.control_dt, autopilot.dt):
            raise ValueError(f"TrafficController: behaviour control_dt = {behavior.control_dt} s and autopilot "
                             f"dt = {autopilot.dt} s differ")
        self.behavior, self.autopilot = behavior, autopilot

    @classmethod
    def from_world(cls, world, archetype, aggressiveness, course, speed,
                   behavior_config: BehaviorConfig | None = None, autopilot_config: AutopilotConfig | None = None,
                   seed: int | None = None, ego_index: int = 0) -> TrafficController:
        """A controller for every vessel slot of ``world`` (:class:`usv_mj.sim.world.World`).

        Args:
            world: Supplies hull lengths and top speeds, the control step, the sim ids and (by default) the seed.
            archetype, aggressiveness, course, speed: (B, V) or (V,) arrays, see :class:`TrafficBehavior`.
            behavior_config, autopilot_config: Defaults if omitted.
            seed: Seed of the behaviour draws; defaults to ``world.seed``.
            ego_index: The ego's vessel slot.
        """
        autopilot = Autopilot.from_world(world, autopilot_config)
        behavior = TrafficBehavior(archetype, aggressiveness, course, speed, autopilot.max_speed.copy(),
                                   config=behavior_config, seed=world.seed if seed is None else seed,
                                   sim_ids=world.sim_ids, control_dt=world.control_dt, ego_index=ego_index)
        return cls(behavior, autopilot)

    @property
    def traffic_mask(self) -> np.ndarray:
        """Which slots the controller drives (all but the ego), (B, V) bool."""
        return self.behavior.traffic_mask

    def __call__(self, eta: np.ndarray, nu: np.ndarray, velocity: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """One control step: actions (B, V, 2), zero in the ego slot, and the traffic mask (B, V).

        Args:
            eta: Poses [north, east, ψ] of all vessels (m, m, rad), (B, V, 3), true or observed.
            nu: Body velocities [u, v, r] (FRD), (B, V, 3).
            velocity: Velocities over ground (m/s), (B, V, 2), where already known (see
                :meth:`TrafficBehavior.step`); by default from eta and nu.
        """
        course, speed = self.behavior.step(eta, nu, velocity)
        mask = self.traffic_mask
        return self.autopilot(eta, nu, course, speed, active=mask), mask.copy()

    def reset(self, ids=None, world=None, **route) -> None:
        """New episode in sims ``ids`` (default all).

        Pass ``world`` after ``World.reset`` or ``World.assign_vessels`` to take over its (randomised or
        re-assigned) hull lengths and top speeds. Keyword arguments (archetype, aggressiveness, course, speed)
        go to :meth:`TrafficBehavior.set_route`.
        """
        rows = slice(None) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)
        max_speed = None if world is None else hull_max_speed(world.hull)[rows]
        length = None if world is None else world.hull.length[rows]
        self.autopilot.reset(ids, max_speed=max_speed, length=length)
        self.behavior.reset(ids, max_speed=max_speed, **route)
