"""Shielded runs are bit-identical for a seed.

ProxSuite 0.8.0's answer to one QP differs in its last bits between ``QP`` objects (it depends on where their
buffers sit on the heap), and a closed loop grows a 1e-19 difference into another trajectory. The shield recomputes every answer on ProxSuite's active set (:mod:`usv_mj.shield.active_set`), so its
output depends on its inputs only. References: the recorded shield QP below, on which 300 fresh ProxSuite objects
gave two different answers about half each before that; brute-force enumeration of active sets for the exact
solution; and the same seeded episodes run twice.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from usv_mj.shield import CBFShield, VesselShieldConfig
from usv_mj.shield.active_set import solve_on_active_set

# A relaxed shield QP recorded from `usv-mj evaluate --suite edge_cases --shield on --seed 3`: variables [delta, tau]
# and six slacks with the exact penalty rho (s^2 / 2 + s), rho = 1e4; rows G u - s <= b. Its optimum is the
# degenerate vertex (0, 1), where |tau +- delta| <= 1 and tau <= 1 meet.
ROWS = np.array([[-0.00584912634984347, -3.499922079061313], [0.007114017871997197, 0.2824070302659767],
                 [0.0680332152536253, 0.22148783288434862], [-0.056953681210795803, 0.21833933118318372],
                 [1.0, 1.0], [-1.0, 1.0]])
BOUNDS = np.array([-3.6411013431697334, 0.17755086645741383, 0.17755086645741383, 0.17755086645741383, 1.0, 1.0])
U_REF = np.array([1.0, -0.2836762237858823])
RHO = 1e4


def relaxed_problem():
    k = len(BOUNDS)
    H = np.diag(np.r_[1.0, 1.0, np.full(k, RHO)])
    g = np.r_[-U_REF, np.full(k, RHO)]
    C = np.hstack([ROWS, -np.eye(k)])
    lo, hi = np.r_[-1.0, -1.0, np.zeros(k)], np.r_[1.0, 1.0, np.full(k, 1e20)]
    return H, g, C, BOUNDS.copy(), lo, hi


def test_the_recorded_qp_gets_one_answer_from_every_proxsuite_object():
    H, g, C, b, lo, hi = relaxed_problem()
    answers, keep = set(), []
    rng = np.random.default_rng(0)
    for _ in range(120):
        shield = CBFShield(-np.ones(2), np.ones(2), VesselShieldConfig().qp)  # the deployment shield's settings
        entry = shield._entry("relaxed", H.shape[0], C.shape[0])
        x, _ = shield._run(entry, H, g, C, b, lo, hi, True)
        answers.add(x.tobytes())
        keep += [shield, np.empty(int(rng.integers(1, 400)))]  # the next objects land elsewhere on the heap
    assert len(answers) == 1
    x = np.frombuffer(answers.pop())
    np.testing.assert_allclose(x[:2], [0.0, 1.0], atol=1e-12)  # the vertex


def brute_force(h, g, C, b, lo, hi):
    """The exact optimum of a tiny diagonal QP by enumerating every active set (equalities solved with numpy)."""
    n, k = len(h), len(b)
    A_all = np.vstack([C, np.eye(n), -np.eye(n)])
    b_all = np.r_[b, hi, -lo]
    best, best_value = None, np.inf
    for size in range(n + 1):
        for active in itertools.combinations(range(len(b_all)), size):
            A, d = A_all[list(active)], b_all[list(active)]
            kkt = np.block([[np.diag(h), A.T], [A, np.zeros((size, size))]])
            try:
                x = np.linalg.solve(kkt, np.r_[-g, d])[:n]
            except np.linalg.LinAlgError:
                continue
            if (A_all @ x - b_all <= 1e-9).all():
                value = 0.5 * x @ (h * x) + g @ x
                if value < best_value - 1e-12:
                    best, best_value = x, value
    return best


def exact_duals(x, h, g, C, b, lo, hi):
    """ProxSuite's dual layout ``[z_rows, z_box]`` at the exact optimum ``x``, from its KKT stationarity."""
    k, n = len(b), len(h)
    rows, at_hi, at_lo = (np.flatnonzero(r > -1e-9) for r in (C @ x - b, x - hi, lo - x))
    A = np.vstack([C[rows], np.eye(n)[at_hi], -np.eye(n)[at_lo]])
    duals = np.linalg.lstsq(A.T, -(h * x + g), rcond=None)[0]
    z = np.zeros(k + n)
    z[rows] = duals[:len(rows)]
    z[k + at_hi] = duals[len(rows):len(rows) + len(at_hi)]
    z[k + at_lo] = -duals[len(rows) + len(at_hi):]
    return z


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("relaxed", [False, True])
def test_active_set_solution_matches_brute_force(seed, relaxed):
    """Plain QPs in 3 variables, and relaxed ones (2 inputs, a slack per row with the penalty rho (s^2/2 + s))."""
    rng = np.random.default_rng(seed)
    m, k = (2, 2) if relaxed else (3, 3)
    G, b = rng.normal(0.0, 1.0, (k, m)), rng.uniform(-0.5, 1.0, k)
    h, g = rng.uniform(0.5, 2.0, m), rng.normal(0.0, 2.0, m)
    lo, hi, C = -np.ones(m), np.ones(m), G
    if relaxed:
        rho = 3.0
        h, g, C = np.r_[h, np.full(k, rho)], np.r_[g, np.full(k, rho)], np.hstack([G, -np.eye(k)])
        lo, hi = np.r_[lo, np.zeros(k)], np.r_[hi, np.full(k, 1e20)]
    x_ref = brute_force(h, g, C, b, lo, hi)
    z = exact_duals(x_ref, h, g, C, b, lo, hi)
    x = solve_on_active_set(h.tolist(), g.tolist(), G.tolist(), b.tolist(), lo.tolist(), hi.tolist(),
                            x_ref.tolist(), z.tolist(), m, 1e-9, 1e-6)
    assert x is not None
    np.testing.assert_allclose(x, x_ref, atol=1e-9)


def test_a_misread_active_set_is_refused():
    # Claiming the row u0 <= 0.5 active while the optimum is the unconstrained u = 0.2 moves x away: refused.
    h, g, C, b = [1.0, 1.0], [-0.2, 0.0], [[1.0, 0.0]], [0.5]
    x = solve_on_active_set(h, g, C, b, [-1.0, -1.0], [1.0, 1.0], [0.2, 0.0], [1.0, 0.0, 0.0], 2, 1e-9, 1e-6)
    assert x is None


def test_two_seeded_shielded_runs_are_identical_array_for_array():
    from usv_mj.control.controllers import make_controller
    from usv_mj.control.deployment import DeploymentConfig
    from usv_mj.control.episodes import run_episodes

    def run():
        actions, keep, solved = [], [], []
        rng = np.random.default_rng()  # unseeded on purpose: the heap differs between the two runs

        def on_step(deployment, step, ended):
            actions.append(np.concatenate([deployment.last["action"], deployment.env.world.eta()[:, 0]], -1))
            keep.append(np.empty(int(rng.integers(1, 4000))))
            solved[:] = [sum(deployment.shield.counters[k] for k in ("solved_warm", "solved_cold", "relaxed"))]

        episodes = run_episodes("edge_case", 2, 1, make_controller("baseline"), num_envs=2,
                                config=DeploymentConfig(shield=True), on_step=on_step, time_limit_s=16.0)
        return np.array(actions), episodes, solved[0]

    (first, first_episodes, solved), (second, second_episodes, _) = run(), run()
    assert first.shape == second.shape == (160, 2, 5) and solved > 20  # QPs solved from step 66 on
    np.testing.assert_array_equal(first, second)
    assert first_episodes == second_episodes
