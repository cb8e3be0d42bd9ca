"""The chart's edges are shield constraints: a shielded usv16 that proposes to run off the map stays on it.

Reference: the map rectangle itself (the ego's bounding circle must stay inside ``[0, H] x [0, W]`` less
``d_safe_boundary``), in the MuJoCo world, against the same run without the shield, which leaves the chart.
"""

from __future__ import annotations

import numpy as np
import pytest

from usv_mj.shield.affine import ego_hull
from usv_mj.shield.vessel import VesselShield, VesselShieldConfig
from usv_mj.shield.vessel_config import KIND_BOUNDARY
from usv_mj.sim.world import World
from usv_mj.vessels import get_vessel

MAP = np.array([1000.0, 1000.0])


def run_to_the_edge(heading: float, start, barrier: str, steps: int = 600, margin: float = 10.0):
    """Two usv16 at full speed on ``heading`` from ``start`` proposing full ahead: env 0 shielded, env 1 not.

    Returns the smallest signed distance of each bounding circle to the chart's edges over the run (m), (2,),
    and the kinds of the barriers the shield enforced.
    """
    world = World([get_vessel("usv16")], num_sims=2, seed=1)
    hull = ego_hull(world.hull)
    speed = float(2.0 * hull.k_forward[0] * hull.n_max[0] ** 2 / hull.d_surge[0])
    world.reset(eta=np.array([[[*start, heading]]] * 2), nu=np.array([[[speed, 0.0, 0.0]]] * 2),
                shaft_speed=np.full((2, 1, 2), hull.n_max[0]))
    config = VesselShieldConfig(barrier=barrier, d_safe_boundary=margin)
    shield = VesselShield(2, world.hull, config)
    radius = 0.5 * hull.length[0]
    worst, kinds = np.full(2, np.inf), set()
    for _ in range(steps):
        eta, nu = world.eta()[:, 0], world.nu()[:, 0]
        proposal = np.tile([0.0, 1.0], (2, 1))
        u, info = shield.filter(proposal, eta, nu, bounds=np.tile(MAP, (2, 1)))
        kinds |= set(info.barrier_kind[0][info.active[0]].tolist())
        u[1] = proposal[1]
        world.step(action=u[:, None])
        p = world.eta()[:, 0, :2]
        worst = np.minimum(worst, np.minimum(p, MAP - p).min(axis=1) - radius)
    return worst, kinds


@pytest.mark.parametrize("barrier", ["predictive", "hocbf"])
@pytest.mark.parametrize(("heading", "start"), [(0.0, (700.0, 500.0)), (-0.5 * np.pi, (500.0, 300.0)),
                                                (0.25 * np.pi, (750.0, 750.0))])
def test_shield_keeps_the_vessel_on_the_chart(barrier, heading, start):
    worst, kinds = run_to_the_edge(heading, start, barrier)
    assert worst[1] < -100.0  # unshielded: off the chart
    assert worst[0] >= 10.0 - 1.0, worst  # shielded: d_safe_boundary inside every edge (1 m of model lag)
    assert KIND_BOUNDARY in kinds


def test_bounds_must_be_positive_extents():
    world = World([get_vessel("usv16")], num_sims=1)
    shield = VesselShield(1, world.hull)
    with pytest.raises(ValueError, match="bounds must be positive finite map extents"):
        shield.filter(np.zeros((1, 2)), np.zeros((1, 3)), np.zeros((1, 3)), bounds=np.array([[1000.0, -1.0]]))


def test_no_bounds_means_no_boundary_barrier():
    world = World([get_vessel("usv16")], num_sims=1)
    shield = VesselShield(1, world.hull)
    eta, nu = np.array([[995.0, 500.0, 0.0]]), np.array([[8.0, 0.0, 0.0]])
    u, info = shield.filter(np.array([[0.0, 1.0]]), eta, nu)
    np.testing.assert_array_equal(u, [[0.0, 1.0]])
    assert not (info.barrier_kind == KIND_BOUNDARY).any()
