"""Episode-set metrics (usv_mj.control.metrics) against hand-computed figures."""

import math

import pytest

from usv_mj.control.metrics import aggregate, safety, wilson_interval

Z = 1.959963984540054  # the 97.5 % quantile of the standard normal


def _wilson(k: int, n: int) -> list[float]:
    """Wilson (1927) 95 % interval, written out: (p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)."""
    p = k / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n)) / (1 + Z * Z / n)
    return [centre - half, centre + half]


EPISODES = [
    {"episode": 2, "outcome": "collision", "success": False, "collision": True, "path_length": 30.0,
     "min_distance": -1.0, "time_s": 9.0, "encounters_judged": 0, "encounters_passed": 0, "decisions": 90.0,
     "shield_interventions": 45.0, "shield_infeasible": 7.0, "emergency_steps": 3.0},
    {"episode": 0, "outcome": "success", "success": True, "collision": False, "path_length": 100.0,
     "min_distance": 10.0, "time_s": 50.0, "encounters_judged": 3, "encounters_passed": 2, "decisions": 500.0,
     "shield_interventions": 5.0, "shield_infeasible": 0.0, "emergency_steps": 0.0},
    {"episode": 1, "outcome": "success", "success": True, "collision": False, "path_length": 200.0,
     "min_distance": 20.0, "time_s": 70.0, "encounters_judged": 1, "encounters_passed": 1, "decisions": 700.0,
     "shield_interventions": 0.0, "shield_infeasible": 0.0, "emergency_steps": 0.0},
]


def test_aggregate_and_wilson_interval_hand_computed():
    summary = aggregate(EPISODES)
    assert summary["episodes"] == 3
    assert summary["success_rate"] == pytest.approx(2 / 3) and summary["collision_rate"] == pytest.approx(1 / 3)
    assert summary["ccr"] == pytest.approx(3 / 4)  # pooled: (2 + 1) / (3 + 1)
    assert summary["mean_path_length"] == pytest.approx(150.0)  # successful episodes only
    assert summary["mean_path_length_all"] == pytest.approx(110.0)
    assert summary["min_distance"] == pytest.approx((10.0 + 20.0 - 1.0) / 3)
    assert summary["success_ci95"] == pytest.approx(_wilson(2, 3))
    assert summary["ccr_ci95"] == pytest.approx(_wilson(3, 4))
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_safety_figures_hand_computed():
    figures = safety(EPISODES)
    assert figures["collision_rate"] == pytest.approx(1 / 3)
    assert figures["collision_ci95"] == pytest.approx(_wilson(1, 3))
    assert figures["min_distance_mean"] == pytest.approx(29.0 / 3) and figures["min_distance_median"] == 10.0
    assert figures["min_distance_p05"] == pytest.approx(-1.0 + 0.1 * 11.0)  # linear between -1 and 10 at 10 %
    assert figures["min_distance_min"] == -1.0
    assert figures["intervention_rate"] == pytest.approx(50.0 / 1290.0)  # decisions changed / all decisions
    assert figures["infeasible_count"] == 7 and figures["emergency_steps"] == 3 and figures["decisions"] == 1290
    assert figures["outcomes"] == {"success": 2, "collision": 1}
    with pytest.raises(ValueError, match="at least one episode"):
        safety([])


def test_figures_do_not_depend_on_the_order_episodes_ended_in():
    """A resumed run's episodes end in another order: the figures must be bit-identical."""
    shuffled = [EPISODES[1], EPISODES[2], EPISODES[0]]
    assert aggregate(shuffled) == aggregate(EPISODES) and safety(shuffled) == safety(EPISODES)
