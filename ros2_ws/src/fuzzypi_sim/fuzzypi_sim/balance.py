"""Balance read-out from contact forces, the same on every plant (no ROS, no physics engine).

The centre of pressure is the normal-force-weighted mean of every robot-ground contact point;
the support polygon the convex hull of the soles (each foot's collision box's lowest face) of
the feet that carry more than :data:`FOOT_CONTACT_FORCE`. A plant hands its engine's contacts
and the feet's poses to :func:`centre_of_pressure` and :func:`support_polygon`, which takes the
hull of the compiled twin of :func:`convex_hull` (``fuzzypi_native.convex_hull``, the same points).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import fuzzypi_native
import numpy as np

FOOT_CONTACT_FORCE = 1.0  # [N] a foot carrying more than this is part of the support polygon


def centre_of_pressure(
    contacts: Iterable[tuple[float, Sequence[float], int]], foot_of: Mapping[int, int], feet: int
) -> tuple[np.ndarray, list[float]]:
    """(centre of pressure (3,) [m], NaN without contact; each foot's normal force [N]) of
    ``contacts``: (normal force [N], world point, the engine's link or body id), ``foot_of``
    mapping a foot's id to its position among the ``feet``. Plain floats: a handful of
    points per step."""
    forces = [0.0] * feet
    total = mx = my = mz = 0.0
    for fn, (x, y, z), link in contacts:
        total += fn
        mx += fn * x
        my += fn * y
        mz += fn * z
        foot = foot_of.get(link)
        if foot is not None:
            forces[foot] += fn
    cop = np.array([mx, my, mz]) / total if total > 0 else np.full(3, np.nan)
    return cop, forces


def support_polygon(
    poses: Iterable[tuple[Sequence[float], Sequence[float]]],
    soles: Sequence[Sequence[tuple[float, float, float]]],
    forces: Sequence[float],
) -> np.ndarray:
    """The convex hull (K, 2) of the soles of the feet in contact: ``poses`` are each foot's
    (world position, rotation matrix as 9 floats, row-major) of the frame ``soles``' corners
    are given in."""
    corners = []
    for (position, r), sole, fn in zip(poses, soles, forces, strict=True):
        if fn > FOOT_CONTACT_FORCE:
            px, py, _ = position
            corners += [
                (px + r[0] * cx + r[1] * cy + r[2] * cz, py + r[3] * cx + r[4] * cy + r[5] * cz)
                for cx, cy, cz in sole
            ]
    return fuzzypi_native.convex_hull(np.array(corners, dtype=float).reshape(-1, 2))


def convex_hull(points: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (Andrew's monotone chain), (K, 2)."""
    if isinstance(points, np.ndarray):
        points = points.tolist()
    pts = sorted(set(map(tuple, points)))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)
    lower, upper = _half_hull(pts), _half_hull(pts[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _half_hull(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """One chain of Andrew's algorithm over ``pts`` in order: each point drops the last kept
    one while the turn from the one before is not to the left."""
    out: list[tuple[float, float]] = []
    for p in pts:
        px, py = p
        while len(out) >= 2:
            (ax, ay), (bx, by) = out[-2], out[-1]
            if not (bx - ax) * (py - ay) - (by - ay) * (px - ax) <= 0:
                break
            out.pop()
        out.append(p)
    return out
