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

The evader's cell is the set of arena points nearer the evader ``e`` than every pursuer
``p_i``: the arena intersected with the half-planes ``(p_i - e) . x <= (p_i - e) . (p_i + e) / 2``
(one per pursuer, bounded by the bisector of ``e`` and ``p_i``). It is computed directly as
that intersection, the arena rectangle clipped by each half-plane in turn (a convex polygon
stays convex), every edge labelled with the wall or the pursuer whose line it lies on: the
edges labelled ``i`` are the edge shared with pursuer ``i``'s cell. About 20 us for five
pursuers, against about 0.5 ms for the whole diagram by :class:`scipy.spatial.Voronoi`
(Qhull, with the generators mirrored across the walls so that the cells are bounded),
which the tests use as the independent reference (agreement to 1e-12 m on random,
crowded and degenerate configurations).

Degenerate inputs (documented, reported, never an exception or a NaN)
---------------------------------------------------------------------
* Points on or outside the walls are moved inside the box shrunk by :data:`INSET` (1 um).
* Pursuers within :data:`COINCIDENT` (1 um) of the evader: the evader's cell is empty (area
  0, no neighbours) and every pursuer heads at the evader.
* Pursuers within :data:`COINCIDENT` of an earlier pursuer share its cell and its edge.
* A shared edge shorter than :data:`COINCIDENT` (cells touching at a vertex only, e.g. four
  co-circular generators) is not an edge: that pursuer heads at the evader.
* If the clipping leaves fewer than three corners anyway (it cannot for an evader strictly
  inside the arena and away from every pursuer; a guard against rounding),
  :attr:`EvaderCell.fallback` is true, the cell is reported as the whole arena with no
  neighbours, and every pursuer heads at the evader (pure pursuit).

Only numpy is used, so the law runs on the Robotarium's hardware allow-list.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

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
        The clipping failed (module notes): the cell is reported as the whole arena with no
        neighbours.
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
    xs, ys = v.tolist()  # (a cell has a few corners: Python floats beat numpy calls)
    twice = sum(
        x * y1 - y * x1
        for x, y, x1, y1 in zip(xs, ys, xs[1:] + xs[:1], ys[1:] + ys[:1], strict=True)
    )
    return 0.5 * twice


_Corner = tuple[float, float]


def _clip(
    corners: list[_Corner], labels: list[int], normal: _Corner, offset: float, label: int
) -> tuple[list[_Corner], list[int]]:
    """Clip a convex polygon by the half-plane ``normal . x <= offset`` (edges labelled).

    ``labels[j]`` names the line the edge from ``corners[j]`` to the next corner lies on;
    the part of the clipping line inside the polygon becomes an edge labelled ``label``.
    """
    nx, ny = normal
    side = [nx * x + ny * y - offset for x, y in corners]
    out: list[_Corner] = []
    out_labels: list[int] = []
    count = len(corners)
    for j in range(count):
        k = j + 1 if j + 1 < count else 0
        (ax, ay), (bx, by), sa, sb = corners[j], corners[k], side[j], side[k]
        if sa <= 0.0:
            out.append((ax, ay))
            out_labels.append(labels[j])
            if sb > 0.0:  # leaving: the cut starts here
                t = sa / (sa - sb)
                out.append((ax + t * (bx - ax), ay + t * (by - ay)))
                out_labels.append(label)
        elif sb <= 0.0:  # entering: the rest of this edge is kept
            t = sa / (sa - sb)
            out.append((ax + t * (bx - ax), ay + t * (by - ay)))
            out_labels.append(labels[j])
    # drop repeated corners (a cut through a corner): the edge after them keeps its label
    keep = [i for i in range(len(out)) if out[i] != out[(i + 1) % len(out)]]
    return [out[i] for i in keep], [out_labels[i] for i in keep]


def _cell_polygon(
    generators: list[_Corner], evader: _Corner, box: Box
) -> tuple[list[_Corner], list[int]]:
    """Return the evader's cell among ``generators`` in ``box``: corners and edge labels.

    Counter-clockwise corners; edge ``j`` (corner ``j`` to ``j + 1``) lies on generator
    ``labels[j]``'s bisector, or on a wall (label -1).
    """
    corners: list[_Corner] = [
        (box.xmin, box.ymin),
        (box.xmax, box.ymin),
        (box.xmax, box.ymax),
        (box.xmin, box.ymax),
    ]
    labels = [-1, -1, -1, -1]
    ex, ey = evader
    for k, (gx, gy) in enumerate(generators):
        nx, ny = gx - ex, gy - ey
        offset = 0.5 * (nx * (gx + ex) + ny * (gy + ey))
        corners, labels = _clip(corners, labels, (nx, ny), offset, k)
        if len(corners) < 3:
            break
    return corners, labels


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
    # (Python floats: a few points, where numpy's per-call cost would dominate); clipped
    # into the box shrunk by INSET as Box.clip would (min of max)
    x0, x1, y0, y1 = box.xmin + INSET, box.xmax - INSET, box.ymin + INSET, box.ymax - INSET
    if 2.0 * INSET >= min(box.width, box.height):
        box.shrink(INSET)  # raises: the box is too small for the inset
    xs, ys = p.tolist()
    points: list[_Corner] = [
        (min(max(x, x0), x1), min(max(y, y0), y1)) for x, y in zip(xs, ys, strict=True)
    ]
    ex, ey = min(max(float(e[0]), x0), x1), min(max(float(e[1]), y0), y1)
    if any(math.hypot(x - ex, y - ey) < COINCIDENT for x, y in points):
        return _empty_cell(n, e, box, fallback=False)
    owner = list(range(n))  # generator index of each pursuer (coincident ones share one)
    kept: list[int] = []
    for i, (x, y) in enumerate(points):
        for k in kept:
            if math.hypot(x - points[k][0], y - points[k][1]) < COINCIDENT:
                owner[i] = k
                break
        else:
            kept.append(i)
    corners, labels = _cell_polygon([points[k] for k in kept], (ex, ey), box)
    if len(corners) < 3:
        return _empty_cell(n, e, box, fallback=True)
    lengths = np.zeros(len(kept))
    midpoints = np.repeat(e[:, None], len(kept), axis=1)
    count = len(corners)
    for j, label in enumerate(labels):
        if label < 0:
            continue  # a wall
        (ax, ay), (bx, by) = corners[j], corners[(j + 1) % count]
        length = math.hypot(bx - ax, by - ay)
        if length >= COINCIDENT:  # (a cell touching at a corner only shares no edge)
            lengths[label] = length
            midpoints[0, label] = 0.5 * (ax + bx)
            midpoints[1, label] = 0.5 * (ay + by)
    # counter-clockwise from the corner of the smallest angle about the evader
    start = min(range(count), key=lambda j: math.atan2(corners[j][1] - ey, corners[j][0] - ex))
    vertices = np.array(corners[start:] + corners[:start]).T
    slot = {k: j for j, k in enumerate(kept)}
    index = np.array([slot[owner[i]] for i in range(n)])
    return EvaderCell(
        vertices=np.ascontiguousarray(vertices),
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
