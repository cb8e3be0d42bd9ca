"""The predictive (look-ahead) clearance barrier of the vessel shield: relative degree 1 in thrust *and* rudder.

The paper's position barrier ``h = ||p||^2 - D^2`` has relative degree 2, and on a twin-propeller hull the rudder
command ``delta`` reaches the position only through the yaw rate: a position HOCBF brakes but does not see a turn
(:mod:`usv_mj.shield.barriers`), and with gains that act late it meets a fast closing vessel when no input is
left that keeps ``D`` (the relaxed path). Here the safety function is evaluated on *predictions* instead:

    h_j(x) = min_{tau in [tau_min, T]}  ||P_j(tau; x) - P_obs(tau)|| - rho(tau) - R,     h = max_j h_j

for backup manoeuvres ``j`` of the own ship (a vessel is safe if one of them keeps it clear):

* **hold**: its current ground velocity ``V`` rotating at its current yaw rate ``r`` (a constant-turn arc,
  ``P(tau) = p + M(tau) V``, ``M(tau) = int_0^tau R(r t) dt``): the way past moving traffic;
* **brake**: full astern along the current course, ``P(tau) = p + s(tau) V/|V|`` with the exact stopping
  distance of the linear surge damping, ``u_dot = -k u - a`` (``k = d_surge / m_11``, ``a = 2 T_rev / m_11``),
  after a reaction delay: the way to stop short of an obstacle ahead, which the hold prediction cannot see
  (against a vessel it counts only if the vessel then passes clear of the stopped own ship for good);
* **flee**: full ahead while turning at the current yaw rate (:class:`FleePath`): the way away from a vessel
  astern or abeam, and out of the way from rest, where the hold prediction has no turn to offer.

The obstacle is predicted at constant velocity, or on its constant-turn arc from its observed yaw rate
(``P_obs(tau) = p_o + M_o(tau) v_o``; ``v_o = 0`` for static obstacles; traffic as observed, noise included), and
``rho(tau) = min(a_o tau^2 / 2, U_o tau)`` optionally widens it by what a lateral acceleration ``a_o`` can make of
its track. ``h >= 0`` says: "with one of the backups, nothing comes within ``R`` in the next ``T`` s". With
``T -> inf``, ``r = 0`` and the hold backup it is the collision-cone condition of Chakravarthy & Ghose (1998)
used as a CBF by Tayal et al. (2024, "A collision cone approach for control barrier functions"); a minimum over
backup trajectories is the backup-set construction of Gurriet et al. (2020, "Scalable safety-critical control of
robotic systems", IEEE Access) and Chen et al. (2021, "Backup control barrier functions: formulation and
comparative study", IEEE CDC), and the maximum over two barriers the non-smooth composition of Glotfelter et al.
(2017, "Nonsmooth barrier functions with applications to multi-robot systems", IEEE L-CSS), whose row is that
of the active one.

Derivative (envelope theorem: at the minimising ``tau*``, interior or on a bound, the variation of ``tau*``
does not enter to first order; the predictions are time-shift invariant, so the obstacle contributes its
predicted velocity ``v_o(tau*)``):

    h_dot = n . ( V - v_o(tau*) ) + (J_V^T n) . V_dot + (n . j_r) r_dot,     n = d(tau*) / ||d(tau*)||

with ``J_V = dP/dV`` and ``j_r = dP/dr`` at ``tau*`` (hold: ``J_V = M``, ``j_r = J N V``, ``N = int_0^tau t R(r t)
dt``, ``J = [[0, -1], [1, 0]]``; brake: ``J_V = (s/U)(I - V_hat V_hat^T) + (ds/dU) V_hat V_hat^T``, ``j_r = 0``),
``V_dot = a0 + P T`` (NED acceleration of the body origin, affine in the propeller thrusts ``T``) and ``r_dot =
rho0 + rho1 . T`` (:func:`usv_mj.shield.affine.yaw_and_position_thrust`). Thrust and the differential thrust of
a turn (through ``r_dot``, weighted by ``n . J N V``, about ``U tau*^2 / 2``) both appear: relative degree 1, and
the QP chooses between braking, speeding up and turning away. The CBF condition with the linear class-K function
``gamma h`` (Ames et al. 2019) is one row per barrier,

    -((J_V^T n) . P + (n . j_r) rho1) T  <=  n . (V - v_o) + (J_V^T n) . a0 + (n . j_r) rho0 + gamma h,

divided by ``tau*`` (a positive scale: the feasible set is unchanged, the bound becomes an acceleration in
m/s^2 like the HOCBF rows). The predictions are sampled every ``dt`` from ``tau_min > 0`` (at ``tau = 0`` the
input would not appear) and, for point obstacles, refined by a parabola through the neighbours of the sampled
minimum. Static polygons use the nearest boundary point to each predicted position (the edge is locally
straight, so the envelope argument holds with the nearest point fixed); a predicted position inside counts with
a negative distance and ``n`` pointing out of the polygon.
"""

from __future__ import annotations

import numpy as np

from usv_mj.geometry import masked_polygons, polygon_signed_distances

_J = np.array([[0.0, -1.0], [1.0, 0.0]])


def turn_integrals(r: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(s1, c1, s2, c2)`` with ``int_0^tau R(r t) dt = [[s1, -c1], [c1, s1]]`` and ``int_0^tau t R(r t) dt =
    [[s2, -c2], [c2, s2]]`` (``R`` the rotation N -> E by ``r t``); broadcasts ``r`` (rad/s) against ``tau`` (s).

    Closed forms, with their Taylor series where ``|r tau| < 1e-2`` (cancellation): ``s1 = sin(r tau) / r``,
    ``c1 = (1 - cos r tau) / r``, ``s2 = (cos r tau + r tau sin r tau - 1) / r^2``, ``c2 = (sin r tau - r tau cos r
    tau) / r^2``.
    """
    r, tau = np.broadcast_arrays(np.asarray(r, dtype=float), np.asarray(tau, dtype=float))
    x = r * tau
    small = np.abs(x) < 1e-2
    rs = np.where(small, 1.0, r)
    x2 = x * x
    sx, cx = np.sin(x), np.cos(x)
    s1 = np.where(small, tau * (1.0 - x2 / 6.0 + x2 * x2 / 120.0), sx / rs)
    c1 = np.where(small, tau * x * (0.5 - x2 / 24.0 + x2 * x2 / 720.0), (1.0 - cx) / rs)
    t2 = tau * tau
    s2 = np.where(small, t2 * (0.5 - x2 / 8.0 + x2 * x2 / 144.0), (cx + x * sx - 1.0) / (rs * rs))
    c2 = np.where(small, t2 * x * (1.0 / 3.0 - x2 / 30.0 + x2 * x2 / 840.0), (sx - x * cx) / (rs * rs))
    return s1, c1, s2, c2


def _apply(s: np.ndarray, c: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """``[[s, -c], [c, s]] @ vec`` broadcast over leading axes (``vec (..., 2)``)."""
    return np.stack([s * vec[..., 0] - c * vec[..., 1], c * vec[..., 0] + s * vec[..., 1]], axis=-1)


def _expand(a: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """``a`` of shape ``(B,)`` or ``(B, 2)`` with axes inserted to broadcast against ``tau (B, ...)``."""
    extra = (1,) * (tau.ndim - 1)
    return a.reshape(a.shape[:1] + extra + a.shape[1:])


def sample_times(tau_min: float, horizon: float, dt: float) -> np.ndarray:
    """The sampled look-ahead times ``tau_min, tau_min + dt, ..., horizon`` (s), the horizon always included."""
    n = max(1, int(np.ceil((horizon - tau_min) / dt - 1e-9)))
    return np.linspace(tau_min, horizon, n + 1)


class HoldPath:
    """The hold backup: own ship at its ground velocity ``V (B, 2)`` turning at its yaw rate ``r (B,)`` from ``p``."""

    def __init__(self, p: np.ndarray, V: np.ndarray, r: np.ndarray):
        self.p, self.V, self.r = p, V, r

    def at(self, tau: np.ndarray) -> np.ndarray:
        """Positions ``(B, ..., 2)`` at times ``tau (B, ...)``."""
        s1, c1, _, _ = turn_integrals(_expand(self.r, tau), tau)
        return _expand(self.p, tau) + _apply(s1, c1, _expand(self.V, tau))

    def velocity(self, tau: np.ndarray) -> np.ndarray:
        x = _expand(self.r, tau) * tau
        return _apply(np.cos(x), np.sin(x), _expand(self.V, tau))

    def jacobian_terms(self, tau: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J_V^T n (B, K, 2), n . j_r (B, K), drift (B, K))`` at ``tau (B, K)`` for directions ``n (B, K, 2)``;
        ``drift`` is the part of ``h_dot`` from states other than ``p``, ``V`` and ``r`` (none here)."""
        s1, c1, s2, c2 = turn_integrals(self.r[:, None], tau)
        jvn = np.stack([s1 * n[..., 0] + c1 * n[..., 1], -c1 * n[..., 0] + s1 * n[..., 1]], -1)  # M^T n
        nv = _apply(s2, c2, np.broadcast_to(self.V[:, None], n.shape))  # N V
        return jvn, np.einsum("bki,bki->bk", n, nv @ _J.T), np.zeros(tau.shape)  # n . J N V


class BrakePath:
    """The brake backup: full astern along the current course from ``p`` at ground velocity ``V (B, 2)``.

    Surge ``u_dot = -k u - a`` after a reaction ``delay`` (s) at constant speed: ``u(t) = (U + a/k) e^{-k t} - a/k``
    until it stops at ``t_s = ln(1 + k U / a) / k``, travelling ``s(t) = (U + a/k)(1 - e^{-k t}) / k - a t / k``.
    ``k (B,)`` 1/s, ``a (B,)`` m/s^2 (> 0).
    """

    def __init__(self, p: np.ndarray, V: np.ndarray, k: np.ndarray, a: np.ndarray, delay: float):
        self.p, self.V, self.k, self.a, self.delay = p, V, k, a, float(delay)
        self.U = np.linalg.norm(V, axis=-1)
        self.dir = np.where(self.U[:, None] > 1e-9, V / np.maximum(self.U, 1e-9)[:, None], 0.0)
        self.t_stop = np.log1p(k * self.U / a) / k

    def _s(self, tau):
        """Travelled distance and its derivative with respect to ``U`` at ``tau (B, ...)``."""
        U, k, a, ts = (_expand(x, tau) for x in (self.U, self.k, self.a, self.t_stop))
        t = np.clip(tau - self.delay, 0.0, None)
        tb = np.minimum(t, ts)
        e = np.exp(-k * tb)
        s = (U + a / k) * (1.0 - e) / k - a * tb / k
        ds = np.where(t < ts, (1.0 - e) / k, U / (a + k * U))
        lead = np.minimum(tau, self.delay)
        return lead * U + s, lead + ds

    def at(self, tau: np.ndarray) -> np.ndarray:
        s, _ = self._s(tau)
        return _expand(self.p, tau) + s[..., None] * _expand(self.dir, tau)

    def velocity(self, tau: np.ndarray) -> np.ndarray:
        U, k, a = (_expand(x, tau) for x in (self.U, self.k, self.a))
        t = np.clip(tau - self.delay, 0.0, None)
        u = np.maximum((U + a / k) * np.exp(-k * t) - a / k, 0.0)
        return u[..., None] * _expand(self.dir, tau)

    def jacobian_terms(self, tau: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, ds = self._s(tau)
        U = np.maximum(self.U, 1e-9)[:, None]
        along = np.einsum("bki,bi->bk", n, self.dir)[..., None] * self.dir[:, None]
        jvn = np.where(self.U[:, None, None] > 1e-9, (s / U)[..., None] * (n - along) + ds[..., None] * along,
                       ds[..., None] * n)
        return jvn, np.zeros(tau.shape), np.zeros(tau.shape)


class FleePath:
    """The flee backup: full ahead while the heading keeps turning at the current yaw rate ``r``.

    In complex notation (``z = north + i east``; a rotation by ``theta`` is a product with ``e^{i theta}``): every
    velocity component decays at the surge damping rate ``k`` and full ahead adds ``a`` along the bow ``b =
    e^{i psi}`` (``U_inf = a / k``, the calm-water top speed), all of it turning at ``r``:
    ``V(t) = e^{i r t} (V e^{-k t} + U_inf (1 - e^{-k t}) b)``, so ``P(tau) = p + A V + U_inf (M - A) b`` with
    ``A = int_0^tau e^{(-k + i r) t} dt`` and ``M = int_0^tau e^{i r t} dt``. Hence ``dP/dV = A`` (as a rotation-
    scaling matrix), ``dP/dr = A_r V + U_inf (M_r - A_r) b`` (``X_r = dX/dr``) and ``dP/dpsi = i U_inf (M - A) b``,
    a drift term of ``h_dot`` as the heading turns. From rest, the yaw acceleration still moves the predicted path
    (through ``dP/dr``): a stopped own ship facing a vessel can turn away and run.
    """

    def __init__(self, p: np.ndarray, V: np.ndarray, psi: np.ndarray, r: np.ndarray, k: np.ndarray, a: np.ndarray):
        self.p, self.V = p[:, 0] + 1j * p[:, 1], V[:, 0] + 1j * V[:, 1]
        self.b, self.r, self.k, self.u_inf = np.exp(1j * psi), r, k, a / k

    def _terms(self, tau):
        r, k = _expand(self.r, tau), _expand(self.k, tau)
        s = -k + 1j * r
        e = np.exp(s * tau)
        A = (e - 1.0) / s
        A_r = 1j * (e * (s * tau - 1.0) + 1.0) / (s * s)
        s1, c1, s2, c2 = turn_integrals(r, tau)
        return A, A_r, s1 + 1j * c1, 1j * (s2 + 1j * c2)

    @staticmethod
    def _real(z: np.ndarray) -> np.ndarray:
        return np.stack([z.real, z.imag], axis=-1)

    def at(self, tau: np.ndarray) -> np.ndarray:
        A, _, M, _ = self._terms(tau)
        p, V, b, u = (_expand(x, tau) for x in (self.p, self.V, self.b, self.u_inf))
        return self._real(p + A * V + u * (M - A) * b)

    def velocity(self, tau: np.ndarray) -> np.ndarray:
        r, k, V, b, u = (_expand(x, tau) for x in (self.r, self.k, self.V, self.b, self.u_inf))
        e = np.exp(-k * tau)
        return self._real(np.exp(1j * r * tau) * (V * e + u * (1.0 - e) * b))

    def jacobian_terms(self, tau: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        A, A_r, M, M_r = self._terms(tau)
        zn = n[..., 0] + 1j * n[..., 1]
        V, b, u, r = self.V[:, None], self.b[:, None], self.u_inf[:, None], self.r[:, None]
        jvn = self._real(np.conj(A) * zn)  # A^T n: the transpose of a rotation-scaling is its conjugate
        q = (np.conj(zn) * (A_r * V + u * (M_r - A_r) * b)).real
        drift = (np.conj(zn) * (1j * u * (M - A) * b)).real * r
        return jvn, q, drift


def point_clearance(path, obs: np.ndarray, obs_vel: np.ndarray, taus: np.ndarray, obs_r: np.ndarray | None = None,
                    margin_accel: np.ndarray | float = 0.0, refine: bool = True,
                    terminal_s: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Smallest predicted clearance of ``path`` (:class:`HoldPath`, :class:`BrakePath`) to point obstacles.

    Args:
        obs, obs_vel: Obstacle points and their velocities, ``(B, K, 2)``.
        taus: Sample times ``(S,)``, increasing, ``taus[0] > 0``.
        obs_r: Obstacle yaw rates (rad/s) ``(B, K)``: the obstacle on its own constant-turn arc; None: straight.
        margin_accel: ``a_o`` (m/s^2, scalar or ``(B, K)``) of the margin ``rho(tau) = min(a_o tau^2 / 2, U_o tau)``
            subtracted from the distance.
        refine: Refine the sampled minimum by the vertex of the parabola through its neighbours, clipped to them.
        terminal_s: For a path that ends at rest (:class:`BrakePath`): also the time, up to this (s), at which a
            straight-moving obstacle passes closest to the resting own ship after the horizon, so that "stop and
            let it pass" only counts if it passes clear for good.

    Returns:
        ``(clearance (B, K), tau* (B, K), d (B, K, 2), obstacle velocity at tau* (B, K, 2))`` with ``clearance =
        ||d|| - rho(tau*)`` and ``d = P_own(tau*) - P_obs(tau*)``.
    """
    obs_r = np.zeros(obs.shape[:2]) if obs_r is None else np.asarray(obs_r, dtype=float)
    speed = np.linalg.norm(obs_vel, axis=-1)
    a = np.broadcast_to(np.asarray(margin_accel, dtype=float), obs.shape[:2])

    turning = bool(np.any(obs_r != 0.0))
    margin = bool(np.any(a != 0.0))

    def obstacle(tau):  # tau (B, K) or (B, K, S)
        extra = (1,) * (tau.ndim - 2)
        vel = obs_vel.reshape(obs_vel.shape[:2] + extra + (2,))
        if not turning:
            return obs.reshape(vel.shape) + tau[..., None] * vel
        s1, c1, _, _ = turn_integrals(obs_r.reshape(obs_r.shape + extra), tau)
        return obs.reshape(vel.shape) + _apply(s1, c1, vel)

    def clearance(tau, own=None):
        if own is None:
            own = path.at(tau.reshape(tau.shape[0], -1)).reshape(tau.shape + (2,))
        d = own - obstacle(tau)
        dist = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
        if margin:
            extra = (1,) * (tau.ndim - 2)
            dist = dist - np.minimum(0.5 * a.reshape(a.shape + extra) * tau * tau,
                                     speed.reshape(speed.shape + extra) * tau)
        return dist, d

    # The own prediction depends on tau alone: evaluate it once on the grid, (B, 1, S, 2) against every obstacle.
    own_grid = path.at(np.broadcast_to(taus, obs.shape[:1] + taus.shape))[:, None]
    grid = np.broadcast_to(taus, obs.shape[:2] + taus.shape)
    dist, _ = clearance(grid, own_grid)
    k = np.argmin(dist, axis=-1)
    tau = taus[k]
    if refine and taus.size >= 3:
        km = np.clip(k, 1, taus.size - 2)
        f0, f1, f2 = (np.take_along_axis(dist, (km + o)[..., None], -1)[..., 0] for o in (-1, 0, 1))
        curv = f0 - 2.0 * f1 + f2
        with np.errstate(divide="ignore", invalid="ignore"):
            shift = np.where(curv > 1e-12, 0.5 * (taus[1] - taus[0]) * (f0 - f2) / curv, 0.0)
        tau = np.clip(taus[km] + shift, taus[np.maximum(k - 1, 0)], taus[np.minimum(k + 1, taus.size - 1)])
    if terminal_s > taus[-1]:
        rest = path.at(np.full(obs.shape[:1], 1e6))  # (B, 2): where the own ship comes to rest
        v2 = np.einsum("bki,bki->bk", obs_vel, obs_vel)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_c = np.einsum("bki,bki->bk", rest[:, None] - obs, obs_vel) / v2
        t_c = np.where((v2 > 1e-12) & (obs_r == 0.0), np.clip(t_c, taus[-1], terminal_s), taus[-1])
        late, _ = clearance(t_c)
        tau = np.where(late < np.take_along_axis(dist, k[..., None], -1)[..., 0], t_c, tau)
    value, d = clearance(tau)
    co, so = np.cos(obs_r * tau), np.sin(obs_r * tau)
    vel_at = np.stack([co * obs_vel[..., 0] - so * obs_vel[..., 1], so * obs_vel[..., 0] + co * obs_vel[..., 1]], -1)
    return value, tau, d, vel_at


def polygon_clearance(path, verts: np.ndarray, vmask: np.ndarray,
                      taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Smallest signed predicted distance of ``path`` to padded polygons ``(B, P, Nv, 2)`` (``vmask (B, P, Nv)``,
    valid vertices first) over the sampled horizon; negative where a predicted position is inside.

    Returns ``(dist (B, P), tau* (B, P), n (B, P, 2), nearest (B, P, 2), usable (B, P))``: ``n`` the unit vector
    that increases the distance (away from the boundary outside, towards it inside), ``nearest`` the boundary
    point then.
    """
    ring, usable = masked_polygons(verts, vmask)  # (B, P, Nv, 2): an unusable polygon is the point (0, 0)
    own = path.at(np.broadcast_to(taus, (verts.shape[0],) + taus.shape))  # (B, S, 2)
    signed, boundary = polygon_signed_distances(own, ring, np.full(usable.shape, verts.shape[-2]))
    signed, boundary = np.moveaxis(signed, 1, 2), np.moveaxis(boundary, 1, 2)  # (B, P, S), (B, P, S, 2)
    k = np.argmin(signed, axis=-1)
    dmin = np.take_along_axis(signed, k[..., None], -1)[..., 0]
    nearest = np.take_along_axis(boundary, k[..., None, None], -2)[..., 0, :]
    offk = np.take_along_axis(own, k.reshape(k.shape[0], -1)[..., None], axis=1).reshape(nearest.shape) - nearest
    norm = np.maximum(np.linalg.norm(offk, axis=-1), 1e-9)
    n = np.where(np.signbit(dmin)[..., None], -1.0, 1.0) * offk / norm[..., None]  # inside: toward the boundary
    return dmin, taus[k], n, nearest, usable


def class_k(h: np.ndarray, gamma: float, max_recovery: float = np.inf) -> np.ndarray:
    """The extended class-K function ``alpha(h)``: ``gamma h`` for ``h >= 0``, ``c tanh(gamma h / c)`` below (``c =
    max_recovery``; strictly increasing, slope ``gamma`` at 0, bounded below by ``-c``)."""
    h = np.asarray(h, dtype=float)
    if not np.isfinite(max_recovery):
        return gamma * h
    return np.where(h >= 0.0, gamma * h, max_recovery * np.tanh(gamma * np.minimum(h, 0.0) / max_recovery))


def predictive_rows(jvn: np.ndarray, q: np.ndarray, drift: np.ndarray, n: np.ndarray, tau: np.ndarray, h: np.ndarray,
                    V: np.ndarray, obs_vel: np.ndarray, a0: np.ndarray, P: np.ndarray, rho0: np.ndarray,
                    rho1: np.ndarray, gamma: float, max_recovery: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``G_T @ T <= b`` in propeller thrust (module docstring), divided by ``tau*``.

    Args:
        jvn, q, drift: ``J_V^T n`` ``(B, K, 2)``, ``n . j_r`` and the drift term ``(B, K)`` of the active backup at
            ``tau*`` (``jacobian_terms`` of :class:`HoldPath`, :class:`BrakePath`, :class:`FleePath`).
        n: Unit gradient directions ``(B, K, 2)``; tau: ``tau*`` ``(B, K)`` (s, > 0); h: barrier values (m).
        V: Own ground velocity ``(B, 2)``; obs_vel: obstacle velocities at ``tau*`` ``(B, K, 2)``.
        a0, P: ``V_dot = a0 + P T``: ``(B, 2)`` and ``(B, 2, 2)``; rho0, rho1: ``r_dot = rho0 + rho1 . T``, ``(B,)``,
            ``(B, 2)``.
        gamma: Class-K gain (1/s): ``alpha(h) = gamma h`` for ``h >= 0``.
        max_recovery: ``c`` (m/s) of the extension ``alpha(h) = c tanh(gamma h / c)`` for ``h < 0`` (inf: linear).

    Returns:
        ``G_T (B, K, 2)`` (m/s^2 per N) and ``b (B, K)`` (m/s^2).
    """
    rows = -(np.einsum("bki,bij->bkj", jvn, P) + q[..., None] * rho1[:, None, :])
    bounds = (np.einsum("bki,bki->bk", n, V[:, None] - obs_vel) + np.einsum("bki,bi->bk", jvn, a0) + q * rho0[:, None]
              + drift + class_k(h, gamma, max_recovery))
    inv = 1.0 / np.maximum(tau, 1e-6)
    return rows * inv[..., None], bounds * inv
