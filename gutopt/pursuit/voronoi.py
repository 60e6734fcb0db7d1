"""The evader's Voronoi cell in a rectangular arena and the Voronoi-partition pursuit law.

Zhou, Zhang, Ding, Huang, Stipanovic and Tomlin, "Cooperative pursuit with Voronoi
partitions", Automatica 72 (2016): the pursuers and the evader partition the arena into
Voronoi cells (every point belongs to the nearest robot); the evader's cell is the set of
points it reaches before any pursuer at equal speeds. Each pursuer whose cell shares an edge
with the evader's moves toward the midpoint ``M_i`` of that edge; the others head at the
evader. The law is the negative gradient of the evader's cell area ``A``: the shared edge
lies on the bisector of ``p_i`` and ``e``, and moving ``p_i`` shifts it, which gives

    dA/dp_i = l_i (p_i - M_i) / |p_i - e|

(``l_i`` the edge's length). Moving ``p_i`` toward ``M_i`` at speed ``v`` therefore changes
the area at the rate ``-l_i v |M_i - p_i| / |p_i - e| < 0`` while the evader stands still.

Cells are bounded by the arena: the generators are mirrored across the four walls and the
whole set goes to :class:`scipy.spatial.Voronoi` (Qhull). For points inside a rectangle the
mirror images never come closer than the originals, and the bisector of a point and its image
is the wall itself, so the cells of the original points are exactly their Voronoi cells
clipped to the arena.

Degenerate inputs (documented, reported, never an exception or a NaN)
---------------------------------------------------------------------
* Points on or outside the walls are moved inside the box shrunk by :data:`INSET` (1 um).
* Pursuers within :data:`COINCIDENT` (1 um) of the evader: the evader's cell is empty (area
  0, no neighbours) and every pursuer heads at the evader.
* Pursuers within :data:`COINCIDENT` of an earlier pursuer share its cell and its edge.
* A shared edge shorter than :data:`COINCIDENT` (cells touching at a vertex only, e.g. four
  co-circular generators) is not an edge: that pursuer heads at the evader.
* If Qhull fails anyway, :attr:`EvaderCell.fallback` is true, the cell is reported as the
  whole arena with no neighbours, and every pursuer heads at the evader (pure pursuit).

Only numpy and scipy are used, so the law runs on the Robotarium's hardware allow-list.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import QhullError, Voronoi

from gutopt._validation import as_array
from gutopt.geometry import ARENA, Box, check_box

__all__ = [
    "COINCIDENT",
    "INSET",
    "EvaderCell",
    "evader_cell",
    "evader_cell_area_gradient",
    "polygon_area",
    "voronoi_references",
]

#: Generators are kept this far inside the walls [m], so none coincides with its mirror image.
INSET: float = 1e-6
#: Points closer than this [m] count as coincident; shorter shared edges count as none.
COINCIDENT: float = 1e-6


@dataclass(frozen=True)
class EvaderCell:
    """The evader's Voronoi cell among the pursuers, clipped to the arena.

    Attributes
    ----------
    vertices : numpy.ndarray, shape (2, K)
        Corners of the (convex) cell, counter-clockwise [m]; empty when ``area == 0``.
    area : float
        Area of the cell [m^2].
    neighbours : numpy.ndarray of bool, shape (N,)
        Whether pursuer ``i``'s cell shares an edge with the evader's.
    edge_lengths : numpy.ndarray, shape (N,)
        Length of that shared edge [m]; 0 for non-neighbours.
    edge_midpoints : numpy.ndarray, shape (2, N)
        Midpoint of that shared edge [m]; the evader's position for non-neighbours.
    fallback : bool
        Qhull failed: the cell is reported as the whole arena with no neighbours.
    """

    vertices: NDArray[np.float64]
    area: float
    neighbours: NDArray[np.bool_]
    edge_lengths: NDArray[np.float64]
    edge_midpoints: NDArray[np.float64]
    fallback: bool = False


def polygon_area(vertices: ArrayLike) -> float:
    """Area [m^2] of a simple polygon by the shoelace formula (positive if counter-clockwise).

    Parameters
    ----------
    vertices : array_like, shape (2, K)
        Corners in order [m]; fewer than three give 0.
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[0] != 2 or v.shape[1] < 3:
        return 0.0
    x, y = v
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _mirrored(points: NDArray[np.float64], box: Box) -> NDArray[np.float64]:
    """``points`` (K, 2) followed by their images across the four walls, shape (5K, 2)."""
    out = [points]
    for axis, wall in ((0, box.xmin), (0, box.xmax), (1, box.ymin), (1, box.ymax)):
        image = points.copy()
        image[:, axis] = 2.0 * wall - image[:, axis]
        out.append(image)
    return np.vstack(out)


def _empty_cell(n: int, evader: NDArray[np.float64], box: Box, fallback: bool) -> EvaderCell:
    if fallback:
        corners = np.array(
            [[box.xmin, box.xmax, box.xmax, box.xmin], [box.ymin, box.ymin, box.ymax, box.ymax]]
        )
        vertices, area = corners, box.width * box.height
    else:
        vertices, area = np.zeros((2, 0)), 0.0
    return EvaderCell(
        vertices=vertices,
        area=float(area),
        neighbours=np.zeros(n, dtype=bool),
        edge_lengths=np.zeros(n),
        edge_midpoints=np.repeat(evader[:, None], n, axis=1),
        fallback=fallback,
    )


def _inputs(
    pursuer_positions: ArrayLike, evader_position: ArrayLike, box: Box
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    p = as_array(pursuer_positions, "pursuer_positions", (2, None), nonempty=True)
    e = as_array(evader_position, "evader_position", (2,))
    check_box(box)
    return p, e


def evader_cell(
    pursuer_positions: ArrayLike, evader_position: ArrayLike, box: Box = ARENA
) -> EvaderCell:
    """Compute the evader's Voronoi cell among the pursuers, bounded by ``box``.

    Parameters
    ----------
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m], N >= 1.
    evader_position : array_like, shape (2,)
        Evader position [m].
    box : Box
        The arena [m].

    Returns
    -------
    EvaderCell
        The cell, its area and the edges it shares with each pursuer (degenerate inputs:
        module notes).

    Raises
    ------
    ValueError
        On wrong shapes or non-finite values.
    """
    p, e = _inputs(pursuer_positions, evader_position, box)
    n = p.shape[1]
    inner = box.shrink(INSET)
    p_in, e_in = inner.clip(p), inner.clip(e)
    if np.any(np.hypot(*(p_in - e_in[:, None])) < COINCIDENT):
        return _empty_cell(n, e, box, fallback=False)
    owner = np.arange(n)  # generator index of each pursuer (coincident ones share one)
    kept: list[int] = []
    for i in range(n):
        for k in kept:
            if math.hypot(*(p_in[:, i] - p_in[:, k])) < COINCIDENT:
                owner[i] = k
                break
        else:
            kept.append(i)
    generators = np.vstack([p_in[:, kept].T, e_in[None, :]])
    evader_index = len(kept)
    try:
        diagram = Voronoi(_mirrored(generators, box))
    except (QhullError, ValueError):
        return _empty_cell(n, e, box, fallback=True)
    lengths = np.zeros(len(kept))
    midpoints = np.repeat(e[:, None], len(kept), axis=1)
    for (a, b), ridge in zip(diagram.ridge_points, diagram.ridge_vertices, strict=True):
        if evader_index not in (a, b):
            continue
        other = int(b if a == evader_index else a)
        if other >= len(kept) or -1 in ridge or len(ridge) != 2:
            continue  # a wall (mirror image) edge; an original's ridges are all finite
        v0, v1 = diagram.vertices[ridge[0]], diagram.vertices[ridge[1]]
        length = math.hypot(*(v1 - v0))
        if length >= COINCIDENT:
            lengths[other] = length
            midpoints[:, other] = 0.5 * (v0 + v1)
    region = diagram.regions[diagram.point_region[evader_index]]
    if -1 in region or len(region) < 3:
        return _empty_cell(n, e, box, fallback=True)
    corners = diagram.vertices[region]
    angles = np.arctan2(corners[:, 1] - e_in[1], corners[:, 0] - e_in[0])
    vertices = np.ascontiguousarray(corners[np.argsort(angles)].T)
    slot = {k: j for j, k in enumerate(kept)}
    index = np.array([slot[int(owner[i])] for i in range(n)])
    return EvaderCell(
        vertices=vertices,
        area=polygon_area(vertices),
        neighbours=lengths[index] > 0.0,
        edge_lengths=lengths[index],
        edge_midpoints=midpoints[:, index],
        fallback=False,
    )


def voronoi_references(
    pursuer_positions: ArrayLike, evader_position: ArrayLike, box: Box = ARENA
) -> tuple[NDArray[np.float64], EvaderCell]:
    """Apply the Voronoi-partition law: return each pursuer's reference point.

    Parameters
    ----------
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m].
    evader_position : array_like, shape (2,)
        Evader position [m].
    box : Box
        The arena [m].

    Returns
    -------
    references : numpy.ndarray, shape (2, N)
        The midpoint of the edge shared with the evader's cell for its neighbours, the
        evader's position for every other pursuer [m].
    cell : EvaderCell
        The evader's cell the references came from.
    """
    cell = evader_cell(pursuer_positions, evader_position, box)
    return cell.edge_midpoints.copy(), cell


def evader_cell_area_gradient(
    pursuer_positions: ArrayLike, evader_position: ArrayLike, box: Box = ARENA
) -> NDArray[np.float64]:
    """Gradient of the evader's cell area with respect to each pursuer's position.

    ``dA/dp_i = l_i (p_i - M_i) / |p_i - e|`` for neighbours, 0 for the others (module
    notes); the law moves every neighbour along ``-dA/dp_i``.

    Parameters
    ----------
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m].
    evader_position : array_like, shape (2,)
        Evader position [m].
    box : Box
        The arena [m].

    Returns
    -------
    numpy.ndarray, shape (2, N)
        ``dA/dp_i`` [m^2/m = m].
    """
    p, e = _inputs(pursuer_positions, evader_position, box)
    cell = evader_cell(p, e, box)
    gap = np.hypot(*(p - e[:, None]))
    scale = np.where(cell.neighbours, cell.edge_lengths / np.maximum(gap, COINCIDENT), 0.0)
    return scale * (p - cell.edge_midpoints)
