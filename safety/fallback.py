"""Fallback of the filter: the slack-relaxed QP (always feasible), then braking.

Relaxed QP, variables ``z = [v; s]`` with one slack ``s_r >= 0`` per pair row and per
boundary axis row:

    min  1/2 ||v - v_nom||^2 + 1/2 rho ||s||^2
    s.t. pair rows            A_pair v - s_pair <= gamma h^3
         boundary rows        l_box - s_box <= v_axis <= u_box + s_box
         octagon rows (hard)  |n_k^T v_i| <= m_i cos(pi/8)
         wheel rows (hard)    |c_iw^T v_i| <= phi_max   (unicycles with wheel limits)
         s >= 0.

``v = 0`` with ``s = max(0, -rhs)`` is feasible (``v = 0`` satisfies the speed and wheel
rows), so the problem always has a unique solution; with a large ``rho`` it violates the
barrier rows as little as possible while never exceeding a speed or wheel limit: the slack
relaxes the safety rows only.  The heavy weight makes the problem badly scaled for ADMM,
so the exact active-set refiner (daqp) is tried first, the configured solver second, and
the configured solver with the moderate weight ``min(rho, 100)`` third.  Braking (all
zero) is the last resort.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from safety.backends.base import QPBackend, QPResult, QPStatus
from safety.pairs import pair_lhs
from safety.wheels import _wheel_entries

__all__ = ["solve_relaxed"]

_S = float(np.sqrt(0.5))


def _pair_block(
    num_robots: int, i: NDArray[np.intp], j: NDArray[np.intp], e: NDArray[np.float64]
) -> sp.csc_matrix:
    k = np.arange(i.size)
    rows = np.concatenate([k, k, k, k])
    cols = np.concatenate([2 * i, 2 * i + 1, 2 * j, 2 * j + 1])
    vals = np.concatenate([-2.0 * e[0], -2.0 * e[1], 2.0 * e[0], 2.0 * e[1]])
    return sp.csc_matrix((vals, (rows, cols)), shape=(i.size, 2 * num_robots))


def _relaxed_problem(
    v_nom: NDArray[np.float64],
    i: NDArray[np.intp],
    j: NDArray[np.intp],
    e: NDArray[np.float64],
    rhs: NDArray[np.float64],
    box: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    face: NDArray[np.float64] | None,
    penalty: float,
    wheels: tuple[NDArray[np.float64], float] | None,
) -> tuple[
    sp.csc_matrix, NDArray[np.float64], sp.csc_matrix, NDArray[np.float64], NDArray[np.float64]
]:
    nv = v_nom.size
    n = nv // 2
    k = i.size
    nb = nv if box is not None else 0
    ns = k + nb
    eye_v = sp.identity(nv, format="csc")
    blocks: list[list[sp.spmatrix | None]] = []
    lower: list[NDArray[np.float64]] = []
    upper: list[NDArray[np.float64]] = []
    if k:
        slack = sp.hstack([-sp.identity(k), sp.csc_matrix((k, nb))])
        blocks.append([_pair_block(n, i, j, e), slack])
        lower.append(np.full(k, -np.inf))
        upper.append(rhs)
    if box is not None:
        to_box = sp.hstack([sp.csc_matrix((nv, k)), sp.identity(nv)])
        blocks.append([eye_v, -to_box])
        lower.append(np.full(nv, -np.inf))
        upper.append(box[1])
        blocks.append([eye_v, to_box])
        lower.append(box[0])
        upper.append(np.full(nv, np.inf))
    if face is not None:
        diag = sp.kron(sp.identity(n), sp.csc_matrix([[_S, _S], [-_S, _S]]))
        both = np.repeat(face, 2)
        blocks.append([eye_v, sp.csc_matrix((nv, ns))])
        blocks.append([diag, sp.csc_matrix((nv, ns))])
        lower += [-both, -both]
        upper += [both, both]
    if wheels is not None:
        coef, bound = wheels
        w_row, w_col = _wheel_entries(n)
        block = sp.csc_matrix((coef.ravel(), (w_row, w_col)), shape=(nv, nv))
        blocks.append([block, sp.csc_matrix((nv, ns))])
        lower.append(np.full(nv, -bound))
        upper.append(np.full(nv, bound))
    if ns:
        blocks.append([sp.csc_matrix((ns, nv)), sp.identity(ns)])
        lower.append(np.zeros(ns))
        upper.append(np.full(ns, np.inf))
    A = sp.bmat(blocks, format="csc") if blocks else sp.csc_matrix((0, nv + ns))
    P = sp.diags(np.concatenate([np.ones(nv), np.full(ns, penalty)]), format="csc")
    q = np.concatenate([-v_nom, np.zeros(ns)])
    return (
        P,
        q,
        A,
        np.concatenate(lower) if lower else np.zeros(0),
        (np.concatenate(upper) if upper else np.zeros(0)),
    )


def solve_relaxed(
    attempts: Sequence[tuple[QPBackend, float]],
    v_nom: NDArray[np.float64],
    pairs: tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]],
    kept: NDArray[np.bool_] | None,
    box: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    face: NDArray[np.float64] | None,
    tol: float,
    wheels: tuple[NDArray[np.float64], float] | None = None,
) -> QPResult:
    """Solve the relaxed QP, trying each (backend, slack weight) in turn until one succeeds.

    Pairs left out by the screening are checked at the answer; if one is violated, the
    problem is solved again with every pair.

    Parameters
    ----------
    attempts : sequence of (QPBackend, float)
        Backends (set up from scratch here) and slack weights ``rho``, tried in order.
    v_nom : numpy.ndarray, shape (2N,)
        Nominal velocities, interleaved [m/s].
    pairs : tuple
        ``(I, J, e, rhs)`` for all pairs (see :func:`safety.pairs.pair_terms`).
    kept : numpy.ndarray of bool or None
        Pairs to include first (None: all).
    box : tuple of numpy.ndarray or None
        Interleaved boundary bounds ``(lower, upper)`` [m/s], or None without boundary.
    face : numpy.ndarray or None
        Octagon face offsets ``m_i cos(pi/8)`` [m/s], or None without speed rows.
    tol : float
        Accepted row violation of the relaxed problem, and tolerance [m^2/s] for the
        check of dropped pairs.
    wheels : tuple or None, optional
        ``(coef, phi_max)``: wheel-row coefficients, shape (N, 2, 2) [rad/m], and the
        wheel-speed bound [rad/s] (hard rows); None without wheel limits.

    Returns
    -------
    QPResult
        The first acceptable answer with ``x`` restricted to the velocities ``v`` (``y``
        dropped), or the last failure.
    """
    i_all, j_all, e_all, rhs_all = pairs
    iterations, solve_time = 0, 0.0
    res = QPResult(None, None, QPStatus.FAILED, 0, 0.0, np.inf, False, "no backend")
    for backend, penalty in attempts:
        use = np.ones(i_all.size, dtype=bool) if kept is None else kept
        for _attempt in range(2):
            P, q, A, lower, upper = _relaxed_problem(
                v_nom,
                i_all[use],
                j_all[use],
                e_all[:, use],
                rhs_all[use],
                box,
                face,
                penalty,
                wheels,
            )
            backend.setup(P, q, A, lower, upper)
            res = backend.solve()
            iterations += res.iterations
            solve_time += res.solve_time
            if res.x is None or use.all():
                break
            lhs = pair_lhs(e_all, i_all, j_all, res.x[: v_nom.size].reshape(-1, 2).T)
            missed = ~use & (lhs > rhs_all + tol)
            if not missed.any():
                break
            use = np.ones(i_all.size, dtype=bool)
        if res.x is not None and res.status.usable and res.primal_residual <= tol:
            return QPResult(
                res.x[: v_nom.size],
                None,
                res.status,
                iterations,
                solve_time,
                res.primal_residual,
                res.polished,
                f"{backend.name}: {res.raw_status}",
            )
    return QPResult(None, None, res.status, iterations, solve_time, np.inf, False, res.raw_status)
