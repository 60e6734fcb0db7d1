"""Last fallback of the filter: each robot's nominal, scaled down until it is safe.

No solver is involved, so this answer always exists and costs one pass over the rows'
nonzeros.  With the exact QP's rows ``l <= A v <= u`` and their *held* bounds
``l' = min(l, 0)``, ``u' = max(u, 0)`` (rows that hold at rest keep their bounds; a violated
row may not get worse), robot ``i`` moves at ``alpha_i v_nom_i`` with the largest
``alpha_i`` in [0, 1] such that, in every row ``r`` it appears in,

    alpha_i c_ri <= u'_r / k_r    and    alpha_i c_ri >= l'_r / k_r,

where ``c_ri`` is robot ``i``'s part of ``a_r v_nom`` and ``k_r`` the number of robots in the
row (2 for a pair, 1 otherwise).  Summing over the row's robots gives ``l' <= a_r v <= u'``:
the answer satisfies every row that standing still satisfies (speed, wheel and boundary
rows, safe pairs) and makes no violated row worse.  Pairs left out by the screening stay
implied: the factors never exceed 1, so a prescaled nominal stays within the speed limits,
and with octagon rows the scaled velocities stay inside them.  Robots moving away from
every neighbour keep their full nominal, so a jam can dissolve from its edge, where braking
would freeze it.  All factors zero is the brake.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

__all__ = ["scaled_nominal"]


def scaled_nominal(
    A: sp.csc_matrix,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    v_nom: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Return the scaled nominal of the module notes, interleaved (2N,) [m/s].

    Parameters
    ----------
    A : scipy.sparse.csc_matrix
        Rows of the exact QP, shape (m, 2N) (columns ``2i``, ``2i + 1`` are robot ``i``).
    lower, upper : numpy.ndarray, shape (m,)
        Their bounds (may be infinite, or ``lower > upper`` where no velocity fits).
    v_nom : numpy.ndarray, shape (2N,)
        Finite nominal velocities, interleaved [m/s].

    Returns
    -------
    numpy.ndarray, shape (2N,)
        ``alpha_i v_nom_i`` per robot.
    """
    m, nv = A.shape
    n = nv // 2
    if A.nnz == 0 or n == 0:
        return v_nom.copy()
    cols = np.repeat(np.arange(nv), np.diff(A.indptr))
    rows = A.indices.astype(np.int64)
    group, slot = np.unique(rows * n + cols // 2, return_inverse=True)
    part = np.bincount(slot, weights=A.data * v_nom[cols], minlength=group.size)
    g_row, g_robot = group // n, group % n
    share = 1.0 / np.bincount(g_row, minlength=m)[g_row]
    up = np.maximum(upper, 0.0)[g_row] * share
    lo = np.minimum(lower, 0.0)[g_row] * share
    alpha_g = np.ones(group.size)
    over = part > up  # part > 0 here, since up >= 0
    alpha_g[over] = up[over] / part[over]
    under = part < lo  # part < 0 here, since lo <= 0
    alpha_g[under] = np.minimum(alpha_g[under], lo[under] / part[under])
    alpha = np.ones(n)
    np.minimum.at(alpha, g_robot, alpha_g)
    return (v_nom.reshape(n, 2) * alpha[:, None]).ravel()
