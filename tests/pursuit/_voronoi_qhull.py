"""The evader's Voronoi cell by scipy.spatial.Voronoi (Qhull): the tests' independent reference.

The whole diagram of the generators mirrored across the four walls (for points inside a
rectangle the images never come closer than the originals and the bisector of a point and
its image is the wall, so the originals' cells are their Voronoi cells clipped to the
arena); the evader's ridges are read off it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import Voronoi

from gutopt.geometry import Box


def qhull_cell(
    generators: np.ndarray, evader: np.ndarray, box: Box, min_edge: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (corners (K, 2) sorted by angle, edge lengths (G,), edge midpoints (2, G))."""
    points = np.vstack([generators, evader[None, :]])
    images = [points]
    for axis, wall in ((0, box.xmin), (0, box.xmax), (1, box.ymin), (1, box.ymax)):
        image = points.copy()
        image[:, axis] = 2.0 * wall - image[:, axis]
        images.append(image)
    diagram = Voronoi(np.vstack(images))
    me, count = len(generators), len(generators)
    lengths, midpoints = np.zeros(count), np.repeat(evader[:, None], count, axis=1)
    for (a, b), ridge in zip(diagram.ridge_points, diagram.ridge_vertices, strict=True):
        if me not in (a, b):
            continue
        other = int(b if a == me else a)
        if other >= count or -1 in ridge:
            continue
        v0, v1 = diagram.vertices[ridge[0]], diagram.vertices[ridge[1]]
        length = math.hypot(*(v1 - v0))
        if length >= min_edge:
            lengths[other], midpoints[:, other] = length, 0.5 * (v0 + v1)
    corners = diagram.vertices[diagram.regions[diagram.point_region[me]]]
    angles = np.arctan2(corners[:, 1] - evader[1], corners[:, 0] - evader[0])
    return corners[np.argsort(angles)], lengths, midpoints
