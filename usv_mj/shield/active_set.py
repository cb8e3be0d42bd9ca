"""The exact solution of a small QP on a known active set, in plain IEEE scalar arithmetic.

ProxSuite 0.8.0's dense solver (the AVX2 build that ``import proxsuite`` loads on x86-64) returns, for the same
problem, answers that differ in the last bits from one ``QP`` object to another: they depend on where the object's
internal buffers sit on the heap (valgrind finds no uninitialised read; an object repeats its own answer, and the
split is about half and half, as a 16- versus 32-byte alignment of a vectorised kernel's operand would give). On a
recorded 8-variable shield QP, 300 fresh objects gave two answers (``9.2765e-17`` and ``9.2955e-17`` for the same
component). Where the objects sit on the heap varies from run to run, and a closed loop amplifies a
1e-19 difference into a different trajectory, so runs with the same seed would not repeat.

:func:`solve_on_active_set` removes the dependence: it takes from ProxSuite only the *active set* (a discrete
choice, made with a tolerance far above the noise) and recomputes the primal solution from the KKT conditions

    H x + g + C_A^T z_A + z_box = 0,   C_A x = c_A,   x_j = bound_j (box-active j),

for diagonal ``H``. The shield's QPs have ``m`` input variables (2: ``[delta, tau]``) and, when relaxed, one slack
per row (rows ``[G, -I]``); an active row's free slack is ``s = G_i u - b_i``, which folds its penalty into the
``m``-variable objective, so every solve is an equality-constrained QP in ``m`` variables (Nocedal & Wright 2006,
"Numerical Optimization", §16.1), its KKT system solved by Gaussian elimination with partial pivoting. Every
operation is a Python float operation in a fixed order, so the result is a function of the problem and the active
set only, at a cost linear in the number of rows.
"""

from __future__ import annotations

import math


def solve_on_active_set(h: list, g: list, rows: list, upper: list, lo: list, hi: list, x_ref: list, z: list,
                        m: int, dual_tol: float, feas_tol: float) -> list | None:
    """The minimiser of ``x^T diag(h) x / 2 + g^T x`` on ProxSuite's active set, or ``None`` if it is not one.

    Args:
        h: Diagonal of the Hessian (> 0), ``n`` floats.
        g: Linear term, ``n`` floats.
        rows: The rows' input part ``G``, ``k`` lists of ``m`` floats: the constraints are ``G x <= upper``, or
            with ``n > m`` (the last ``k = n - m`` variables the rows' slacks) ``[G, -I] x <= upper``. Lower row
            bounds never bind.
        upper: Row bounds, ``k`` floats.
        lo, hi: Box bounds, ``n`` floats each.
        x_ref: ProxSuite's solution, ``n`` floats.
        z: ProxSuite's duals ``[z_rows (k), z_box (n)]``: a row is active where ``z_i > dual_tol``, a box bound
            where ``|z_box_j| > dual_tol`` (upper for positive, lower for negative).
        m: Number of input variables (the rest are slacks).
        dual_tol: Activity threshold of the duals.
        feas_tol: Accepted violation of rows and box by the recomputed solution (relative to ``1 + |bound|`` for
            rows), and its accepted distance from ``x_ref`` (relative to ``1 + |x_ref|``). The multipliers are not
            checked: at a degenerate vertex their split is not unique; ProxSuite's status and the caller's KKT
            test certify optimality.

    Returns:
        ``x`` (``n`` floats), or ``None`` where it violates a constraint or lies away from ``x_ref`` (the active
        set was misread); the caller then keeps ProxSuite's answer. Dependent active rows (a degenerate vertex,
        e.g. ``|tau +- delta| <= 1`` and ``tau <= 1`` meeting at ``(0, 1)``) are resolved in index order, box
        bounds first.
    """
    n, k = len(h), len(upper)
    slacks = n > m
    zb = z[k:]
    fixed = [hi[j] if zb[j] > dual_tol else lo[j] if zb[j] < -dual_tol else None for j in range(m)]
    Q = [[h[p] if p == q else 0.0 for q in range(m)] for p in range(m)]
    c = list(g[:m])
    equalities, penalised = [], []
    for i in range(k):
        if not z[i] > dual_tol:
            continue
        a, j = rows[i], m + i
        if slacks and not zb[j] < -dual_tol:  # a free slack s = a u - b: h_s s^2 / 2 + g_s s in terms of u
            penalised.append(i)
            for p in range(m):
                c[p] += (g[j] - h[j] * upper[i]) * a[p]
                for q in range(m):
                    Q[p][q] += h[j] * a[p] * a[q]
        else:
            equalities.append(i)
    u = _equality_qp(Q, c, [rows[i] for i in equalities], [upper[i] for i in equalities], fixed)
    x = u + [0.0] * (n - m)
    for i in penalised:
        x[m + i] = sum(a * v for a, v in zip(rows[i], u)) - upper[i]
    if not all(math.isfinite(v) and lo[j] - feas_tol <= v <= hi[j] + feas_tol for j, v in enumerate(x)):
        return None
    for i, (r, b) in enumerate(zip(rows, upper)):
        if sum(a * v for a, v in zip(r, u)) - (x[m + i] if slacks else 0.0) - b > feas_tol * (1.0 + abs(b)):
            return None
    if any(abs(v - w) > feas_tol * (1.0 + abs(w)) for v, w in zip(x, x_ref)):
        return None
    return x


def _equality_qp(Q: list, c: list, A: list, d: list, fixed: list) -> list:
    """``argmin x^T Q x / 2 + c^T x`` s.t. ``A x = d`` and ``x_j = fixed[j]`` where not None (Q positive definite).

    Rows are taken in order, each kept only if independent of the fixed variables and the rows kept before it
    (Gram-Schmidt, relative tolerance 1e-9); the KKT system ``[Q_F A_F^T; A_F 0] [x_F; lam] = [-c_F; d_F]`` on the
    free variables ``F`` is solved by Gaussian elimination with partial pivoting.
    """
    m = len(c)
    free = [j for j in range(m) if fixed[j] is None]
    x = [0.0 if v is None else v for v in fixed]
    cf = [c[p] + sum(Q[p][q] * x[q] for q in range(m) if fixed[q] is not None) for p in free]
    kept, basis, rhs = [], [], []
    for a, b in zip(A, d):
        row = [a[j] for j in free]
        residual = list(row)
        for e in basis:
            dot = sum(r * v for r, v in zip(residual, e))
            residual = [r - dot * v for r, v in zip(residual, e)]
        norm, scale = math.sqrt(sum(r * r for r in residual)), math.sqrt(sum(r * r for r in row))
        if len(kept) < len(free) and norm > 1e-9 * scale:
            basis.append([r / norm for r in residual])
            kept.append(row)
            rhs.append(b - sum(a[j] * x[j] for j in range(m) if fixed[j] is not None))
    f, e = len(free), len(kept)
    K = [[Q[p][q] for q in free] + [kept[r][i] for r in range(e)] + [-cf[i]] for i, p in enumerate(free)]
    K += [kept[r] + [0.0] * e + [rhs[r]] for r in range(e)]
    solution = _gauss(K)
    for i, j in enumerate(free):
        x[j] = solution[i]
    return x


def _gauss(M: list) -> list:
    """Solve the augmented system ``M = [A | b]`` (s x (s + 1), A nonsingular) by Gaussian elimination with
    partial pivoting."""
    s = len(M)
    for col in range(s):
        pivot = max(range(col, s), key=lambda r: abs(M[r][col]))
        M[col], M[pivot] = M[pivot], M[col]
        for r in range(col + 1, s):
            factor = M[r][col] / M[col][col]
            M[r] = M[r][:col] + [a - factor * b for a, b in zip(M[r][col:], M[col][col:])]
    x = [0.0] * s
    for col in range(s - 1, -1, -1):
        x[col] = (M[col][s] - sum(M[col][q] * x[q] for q in range(col + 1, s))) / M[col][col]
    return x
