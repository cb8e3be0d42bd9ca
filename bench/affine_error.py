"""Benchmark: error of the shield's control-affine vessel model (paper §3.6.1) against the full simulation.

For each bundled vessel class, ``--states`` random states (surge in [-0.3, 1] U_max, sway in [-0.1, 0.1] U_max,
yaw rate in [-1, 1] r_max, any heading; U_max and r_max from the class's own thrust and damping) and random held
actions ``[delta, tau]`` in ``[-1, 1]^2`` are simulated by :class:`usv_mj.sim.world.World` (true state, still water,
10 Hz control, 0.02 s physics) and predicted by integrating ``x_dot = f(x) + g(x) u``
(:func:`usv_mj.shield.affine.predict`, RK4) with the same held action. Per vessel, horizon (0.1, 0.5, 1 s) and
allocation model (``piecewise``: the exact steady thrust map; ``forward``: the forward-region gain) it reports
the median and 95th percentile of the position error and the median velocity-over-ground error.

* The shafts start at the steady speed of another random action (the previous command), so the shaft-speed lag
  the model neglects acts at every start: ``position_error_*`` and ``velocity_error_*``.
* ``*_no_lag_*``: the same with the shafts starting at the held command, which isolates the lag: the difference
  between the two is the lag's effect.
* ``frozen_position_error_median_m``: the second-order extrapolation ``p0 + p_dot0 t + (a0 + A1 u) t^2 / 2`` with
  ``a0, A1`` frozen at the start, which is what one HOCBF row assumes.

Run ``python bench/affine_error.py`` from the repository root; it prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_mj.runs import to_jsonable, versions  # noqa: E402
from usv_mj.shield.affine import (  # noqa: E402
    ego_hull,
    position_acceleration_affine,
    position_velocity,
    predict,
    thrust_limits,
)
from usv_mj.vessels import VESSEL_NAMES, action_to_shaft_speeds, get_vessel  # noqa: E402
from usv_mj.sim.world import World  # noqa: E402


def speed_limits(hull) -> tuple[np.ndarray, np.ndarray]:
    """Top surge speed ``2 T_fwd / d_surge`` (m/s) and the yaw rate where yaw damping meets ``l (T_fwd + T_rev)``."""
    t_fwd, t_rev = thrust_limits(hull)
    moment = hull.prop_offset * (t_fwd + t_rev)
    a, b = hull.d_yaw_quadratic, hull.d_yaw
    r_max = np.where(a > 0, (-b + np.sqrt(b * b + 4 * a * moment)) / (2 * np.maximum(a, 1e-12)), moment / b)
    return 2.0 * t_fwd / hull.d_surge, r_max


def simulate(world: World, eta0, nu0, shaft0, action, steps: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """True ``(position, ground velocity)`` after each of ``steps`` control steps with ``action`` held."""
    world.reset(eta=eta0[:, None], nu=nu0[:, None], shaft_speed=shaft0[:, None], randomize=False)
    out = []
    for _ in range(steps):
        world.step(action=action[:, None])
        out.append((world.eta()[:, 0, :2].copy(), world.ground_velocity()[:, 0].copy()))
    return out


def measure(name: str, n: int, horizons: list[float], seed: int) -> list[dict]:
    rng = np.random.default_rng([seed, VESSEL_NAMES.index(name)])
    world = World([get_vessel(name)], num_sims=n, seed=seed)
    hull = ego_hull(world.hull)
    u_max, r_max = speed_limits(hull)
    nu0 = np.stack([rng.uniform(-0.3, 1.0, n) * u_max, rng.uniform(-0.1, 0.1, n) * u_max,
                    rng.uniform(-1.0, 1.0, n) * r_max], -1)
    eta0 = np.stack([np.zeros(n), np.zeros(n), rng.uniform(-np.pi, np.pi, n)], -1)
    action, previous = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 2))

    def shafts(a):
        return action_to_shaft_speeds(a, hull.k_forward, hull.k_reverse, hull.n_min, hull.n_max)

    dt = world.control_dt
    steps = int(round(max(horizons) / dt))
    lagged = simulate(world, eta0, nu0, shafts(previous), action, steps)
    no_lag = simulate(world, eta0, nu0, shafts(action), action, steps)
    p0, v0 = eta0[:, :2], position_velocity(eta0, nu0)
    rows = []
    for allocation in ("piecewise", "forward"):
        forward = allocation == "forward"
        a0, A1 = position_acceleration_affine(eta0, nu0, hull, reference_action=None if forward else action)
        acc = a0 + np.einsum("bij,bj->bi", A1, action)
        for horizon in horizons:
            k = int(round(horizon / dt)) - 1
            eta, nu = predict(eta0, nu0, hull, action, horizon, forward_gain=forward)
            p, v = eta[:, :2], position_velocity(eta, nu)
            err_p = np.linalg.norm(lagged[k][0] - p, axis=-1)
            err_v = np.linalg.norm(lagged[k][1] - v, axis=-1)
            err_p0 = np.linalg.norm(no_lag[k][0] - p, axis=-1)
            frozen = p0 + v0 * horizon + 0.5 * acc * horizon**2
            rows.append({
                "vessel": name, "horizon_s": horizon, "allocation": allocation,
                "position_error_median_m": float(np.median(err_p)),
                "position_error_p95_m": float(np.percentile(err_p, 95)),
                "velocity_error_median_m_s": float(np.median(err_v)),
                "velocity_error_p95_m_s": float(np.percentile(err_v, 95)),
                "position_error_median_no_lag_m": float(np.median(err_p0)),
                "position_error_p95_no_lag_m": float(np.percentile(err_p0, 95)),
                "frozen_position_error_median_m": float(np.median(np.linalg.norm(lagged[k][0] - frozen, axis=-1))),
                "distance_travelled_median_m": float(np.median(np.linalg.norm(lagged[k][0] - p0, axis=-1))),
                "shaft_time_constant_s": float(hull.shaft_time_constant[0]),
                "top_speed_m_s": float(u_max[0]),
            })
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=512, help="random states per vessel class")
    parser.add_argument("--horizons", type=float, nargs="+", default=[0.1, 0.5, 1.0], help="seconds, multiples of 0.1")
    parser.add_argument("--vessels", nargs="+", default=list(VESSEL_NAMES), choices=VESSEL_NAMES)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    results = [row for name in args.vessels for row in measure(name, args.states, args.horizons, args.seed)]
    meta = versions()
    meta.update(states=args.states, seed=args.seed, horizons_s=args.horizons, wall_s=time.perf_counter() - t0,
                sampling="u in [-0.3, 1] U_max, v in [-0.1, 0.1] U_max, r in [-1, 1] r_max, psi uniform; "
                         "actions and previous actions uniform in [-1, 1]^2; still water, true state",
                integrator="RK4, 0.02 s steps; World: 0.1 s control, 0.02 s physics")
    print(json.dumps(to_jsonable({"results": results, "meta": meta}), indent=1))


if __name__ == "__main__":
    main()
