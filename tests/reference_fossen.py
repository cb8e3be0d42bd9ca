"""An independent reference: Fossen's 3-DOF Otter model written out with plain matrices, for scipy.

This deliberately shares no code with usv_mj.sim.hydrodynamics or usv_mj.sim.world: the matrices are
written as in Fossen (2021) (M = M_RB + M_A, C_RB angular-velocity form eq. 3.63, C_A eq. 6.51,
linear + quadratic yaw damping, cross-flow strip theory eq. 6.130 with Fossen's 21 stations), the
current enters through nu_r with the body-frame rotation term nu_c_dot = -S(r) nu_c, the shaft speed
through its first-order lag, and the state is integrated in NED with solve_ivp.
State: [north, east, psi, u, v, r, n1, n2].
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

HOERNER = (
    [0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336, 0.9880, 1.3081, 1.6392,
     1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031],
    [1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796, 0.8284, 0.7599, 0.6914,
     0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593],
)


def make_rhs(p, schedule, current_ned=(0.0, 0.0)):
    """Right-hand side for vessel parameters ``p`` (a VesselParams) and a command schedule t -> (n1, n2)."""
    m, xg = p.mass, p.x_g
    iz = p.inertia_cg + m * xg**2
    M = np.array([[m - p.x_udot, 0, 0], [0, m - p.y_vdot, m * xg - p.y_rdot], [0, m * xg - p.y_rdot, iz - p.n_rdot]])
    Minv = np.linalg.inv(M)
    draft = p.mass / (2 * 1025.0 * p.block_coefficient * p.length * p.pontoon_beam)
    cd = np.interp(p.pontoon_beam / (2 * draft), *HOERNER)
    vc_n, vc_e = current_ned

    def rhs(t, x):
        north, east, psi, u, v, r, n1, n2 = x
        c, s = np.cos(psi), np.sin(psi)
        uc, vc = c * vc_n + s * vc_e, -s * vc_n + c * vc_e
        nu = np.array([u, v, r])
        nu_r = nu - np.array([uc, vc, 0.0])
        ur, vr = nu_r[0], nu_r[1]
        C_RB = np.array([[0, -m * r, -m * xg * r], [m * r, 0, 0], [m * xg * r, 0, 0]])
        a1, a2 = -p.x_udot * ur, -p.y_vdot * vr - p.y_rdot * r
        C_A = np.array([[0, 0, -a2], [0, 0, a1], [a2, -a1, 0]])
        D = np.diag([p.d_surge, p.d_sway, p.d_yaw])
        # Cross-flow: Fossen's loop over 21 stations.
        dx, y_h, n_h = p.length / 20, 0.0, 0.0
        for i in range(21):
            xl = -p.length / 2 + i * dx
            ucf = abs(vr + xl * r) * (vr + xl * r)
            y_h -= 0.5 * 1026.0 * draft * cd * ucf * dx
            n_h -= 0.5 * 1026.0 * draft * cd * xl * ucf * dx
        thrust = [(p.k_forward if n > 0 else p.k_reverse) * n * abs(n) for n in (n1, n2)]
        tau = np.array([thrust[0] + thrust[1], 0.0, p.prop_offset * (thrust[0] - thrust[1])])
        tau_damp = -D @ nu_r
        tau_damp[2] -= p.d_yaw_quadratic * abs(r) * r
        nu_r_dot = Minv @ (tau + tau_damp + np.array([0, y_h, n_h]) - C_RB @ nu_r - C_A @ nu_r)
        nu_c_dot = np.array([r * vc, -r * uc, 0.0])  # -S(r) nu_c
        nu_dot = nu_r_dot + nu_c_dot
        cmd = schedule(t)
        n_dot = [(cmd[0] - n1) / p.shaft_time_constant, (cmd[1] - n2) / p.shaft_time_constant]
        return np.array([c * u - s * v, s * u + c * v, r, *nu_dot, *n_dot])

    return rhs


def integrate(p, schedule, duration, current_ned=(0.0, 0.0), times=None, breakpoints=()):
    """Integrate from rest at the origin heading north; return (t, states) at ``times``.

    ``breakpoints`` are the schedule's switching times: integration restarts there so that the
    discontinuous commands are resolved exactly.
    """
    edges = [0.0, *sorted(b for b in breakpoints if 0 < b < duration), duration]
    state = np.zeros(8)
    rhs = make_rhs(p, schedule, current_ned)
    ts, xs = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sol = solve_ivp(rhs, (a, b), state, rtol=1e-10, atol=1e-10, method="DOP853", dense_output=True)
        eval_t = sol.t if times is None else times[(times >= a) & (times <= b)]
        if len(eval_t):
            ts.append(eval_t)
            xs.append(sol.sol(eval_t).T.reshape(len(eval_t), 8))
        state = sol.y[:, -1]
    return np.concatenate(ts), np.concatenate(xs)
