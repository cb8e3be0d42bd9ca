"""Traffic vessels end to end: route, behaviour, chart guard and autopilot, batched over (B, V).

One control step of :class:`TrafficController`:

1. route following (:mod:`usv_mj.traffic.route`): each routed vessel's active leg gives its route course, which
   becomes the behaviour's nominal course;
2. the behaviour archetype (:mod:`usv_mj.traffic.behaviors`) gives the desired course and speed; where it
   follows the route (it commands the route course), the LOS course and the arrival slow-down replace it;
3. the chart guard (:mod:`usv_mj.traffic.guard`) turns courses that would run aground onto the nearest clear one,
   its look-ahead carried by the water's drift (``water_velocity``: the world's current and wave drift at each
   vessel, as a skipper reads it from the tidal atlas; set by :meth:`from_world` and :meth:`reset` with ``world``);
4. the autopilot (:mod:`usv_mj.traffic.autopilot`) turns course and speed into actions [δ, τ]; stopped vessels
   (aground, :meth:`TrafficController.stop`) get a zero action.

Without routes and charts (:meth:`TrafficController.reset` without ``routes`` / ``charts``) steps 1 and 3 do
nothing. Typical use, the ego driven by a policy in slot 0::

    controller = TrafficController.from_world(world, archetype, aggressiveness, course, speed)
    for _ in range(steps):
        traffic_action, mask = controller(world.eta(), world.nu())       # or world.observe()
        action = np.where(mask[..., None], traffic_action, ego_action)   # ego_action: (B, V, 2)
        world.step(action=action)
"""

from __future__ import annotations

import numpy as np

from usv_mj.geometry import wrap_pi
from usv_mj.traffic.autopilot import Autopilot, AutopilotConfig, hull_max_speed
from usv_mj.traffic.behaviors import BehaviorConfig, TrafficBehavior
from usv_mj.traffic.guard import ChartArrays, CourseGuard, GuardConfig
from usv_mj.traffic.route import RouteConfig, Routes


class TrafficController:
    """Route, :class:`TrafficBehavior`, chart guard and :class:`Autopilot` of (B, V) slots (module docstring).

    Args:
        behavior: The archetypes of the vessel slots, (B, V).
        autopilot: An autopilot of the same (B, V) shape and control time step.
        beam: Hull beams (m), (B, V), for the guard's clearance (default: half the hull length).
        route_config, guard_config: Defaults if omitted.

    Attributes:
        routes: The :class:`~usv_mj.traffic.route.Routes` of the slots.
        chart: The :class:`~usv_mj.traffic.guard.ChartArrays` of the sims.
        guard: The :class:`~usv_mj.traffic.guard.CourseGuard` (``guard.turned``: the slots it corrects).
        stopped: Slots whose propulsion is off (aground), (B, V) bool.
    """

    def __init__(self, behavior: TrafficBehavior, autopilot: Autopilot, beam=None,
                 route_config: RouteConfig | None = None, guard_config: GuardConfig | None = None):
        if behavior.shape != autopilot.shape:
            raise ValueError(f"TrafficController: behaviour shape {behavior.shape} and autopilot shape "
                             f"{autopilot.shape} differ; both must be (B, V) of the same world")
        if not np.isclose(behavior.control_dt, autopilot.dt):
            raise ValueError(f"TrafficController: behaviour control_dt = {behavior.control_dt} s and autopilot "
                             f"dt = {autopilot.dt} s differ")
        self.behavior, self.autopilot = behavior, autopilot
        shape = behavior.shape
        self.beam = 0.5 * autopilot.length if beam is None else np.array(np.broadcast_to(beam, shape), float)
        self.routes = Routes(shape, route_config)
        self.chart = ChartArrays(shape[0])
        self.guard = CourseGuard(shape, guard_config)
        self.stopped = np.zeros(shape, bool)
        self._steps = np.zeros(shape[0], np.int64)  # control steps since each sim's reset (the guard's phase)
        self._charted = False  # whether any sim has a chart with obstacles (else the guard is skipped)
        self.water_velocity = None  # () -> (B, V, 2) water velocity over ground at the vessels (m/s), or None

    @classmethod
    def from_world(cls, world, archetype, aggressiveness, course, speed,
                   behavior_config: BehaviorConfig | None = None, autopilot_config: AutopilotConfig | None = None,
                   seed: int | None = None, ego_index: int = 0, route_config: RouteConfig | None = None,
                   guard_config: GuardConfig | None = None) -> TrafficController:
        """A controller for every vessel slot of ``world`` (:class:`usv_mj.sim.world.World`).

        Args:
            world: Supplies hull lengths and top speeds, the control step, the sim ids and (by default) the seed.
            archetype, aggressiveness, course, speed: (B, V) or (V,) arrays, see :class:`TrafficBehavior`.
            behavior_config, autopilot_config, route_config, guard_config: Defaults if omitted.
            seed: Seed of the behaviour draws; defaults to ``world.seed``.
            ego_index: The ego's vessel slot.
        """
        autopilot = Autopilot.from_world(world, autopilot_config)
        behavior = TrafficBehavior(archetype, aggressiveness, course, speed, autopilot.max_speed.copy(),
                                   config=behavior_config, seed=world.seed if seed is None else seed,
                                   sim_ids=world.sim_ids, control_dt=world.control_dt, ego_index=ego_index)
        controller = cls(behavior, autopilot, _beams(world, np.arange(world.num_sims)), route_config, guard_config)
        controller.water_velocity = world.current_velocity
        return controller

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
        routes, routed = self.routes, self.routes.routed
        any_route = routed.any()
        if any_route:
            routes.guide(eta, self.autopilot.length)
            np.copyto(self.behavior.course, routes.course, where=routed)
        course, speed = self.behavior.step(eta, nu, velocity)
        mask = self.traffic_mask
        if any_route:  # where the behaviour follows its route: LOS course and arrival slow-down
            follow = routed & mask & (np.abs(wrap_pi(course - routes.course)) < 1e-9)
            np.copyto(course, routes.los_course, where=follow)
            np.multiply(speed, routes.speed_scale, out=speed, where=follow)
        driven = mask & ~self.stopped
        if self._charted:
            drift = None if self.water_velocity is None else self.water_velocity()
            self.guard(self.chart, eta, driven, self.autopilot.length, self.beam, course, speed, routes.los_course,
                       routed, self._steps, drift)
        self._steps += 1
        return self.autopilot(eta, nu, course, speed, active=driven), mask.copy()

    def stop(self, mask: np.ndarray) -> None:
        """Turn the propulsion of the slots ``mask`` (B, V) off until their sim's next :meth:`reset` (a vessel
        aground: zero action, it keeps only its momentum)."""
        self.stopped |= np.asarray(mask, bool) & self.traffic_mask

    def reset(self, ids=None, world=None, routes=None, charts=None, **route) -> None:
        """New episode in sims ``ids`` (default all).

        Args:
            ids: The sims.
            world: Pass it after ``World.reset`` or ``World.assign_vessels`` to take over its (randomised or
                re-assigned) hull lengths, beams and top speeds, and its water velocity (the guard's drift).
            routes: Per sim of ``ids``, per slot, the route waypoints ((n, 2) m) or None (:meth:`Routes.set`);
                None: no routes (every vessel holds its course).
            charts: Per sim of ``ids``, its :class:`~usv_mj.traffic.guard.ChartField`; None: no chart (no guard).
            **route: archetype, aggressiveness, course, speed, for :meth:`TrafficBehavior.set_route`.
        """
        rows = np.arange(self.behavior.shape[0]) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)
        max_speed = None if world is None else hull_max_speed(world.hull)[rows]
        length = None if world is None else world.hull.length[rows]
        self.autopilot.reset(rows, max_speed=max_speed, length=length)
        self.behavior.reset(rows, max_speed=max_speed, **route)
        if world is not None:
            self.beam[rows] = _beams(world, rows)
            self.water_velocity = world.current_velocity
        self.routes.set(rows, routes if routes is not None else [[] for _ in rows])
        if charts is not None:
            self.chart.set(rows, charts)
            self._charted = bool(np.isfinite(self.chart.extent[:, 0]).any())
        self.stopped[rows], self._steps[rows] = False, 0
        self.guard.reset(rows)


def _beams(world, rows: np.ndarray) -> np.ndarray:
    """Hull beams (m) of the sims ``rows`` of ``world``, (n, V) (a loop over resets, not steps)."""
    return np.array([[params.beam for params in world.slot_params[i]] for i in rows], float)
