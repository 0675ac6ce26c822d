"""Rigid ground shapes for the tire contact, and the one function that selects the ground query.

The structure asks the ground through :func:`ground_query_points` (many points, the shape chosen
once) and :func:`ground_query` (one point)::

    gap, nx, ny, nz = ground_query(code, gpar, terrain, x, y, z)

``gap`` is the signed distance of the point ``(x, y, z)`` from the ground surface along the ground
normal (positive = above / outside, negative = penetration) and ``n`` the outward unit normal there.
``code`` selects the shape, ``gpar`` carries its numbers, ``terrain`` is a
:class:`hsstm_mj.terrain.grid_numba.TerrainArrays` (a dummy one for the analytic shapes):

- :data:`GROUND_PLANE`: a plane through ``gpar[0:3]`` with unit normal ``gpar[3:6]``.
- :data:`GROUND_CLEATS`: the horizontal plane ``z = gpar[0]`` plus ``int(gpar[1])`` boxes standing on
  it, box ``b`` described by ``gpar[2 + 8 b : 10 + 8 b] = (cx, cy, yaw, length, width, height,
  edge_radius, 0)``: centre of its footprint, yaw of its length axis from world x [rad], its length
  (along its own x), width, height and the radius rounding all its edges. The union is taken as the
  minimum of the signed distances, which makes edges round, as a tire sees a real cleat.
- :data:`GROUND_GRID`: the terrain height field (bilinear height, normal from the slopes, SPEC (162));
  ``gap = (z - h) n_z`` (the normal distance to the local tangent plane).

:func:`resolve_ground` turns whatever the caller passes as ``terrain`` into ``(code, gpar, terrain)``
and :func:`ground_query_points` selects the query: together they are the single place to change
when a new ground representation arrives.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hsstm_mj.errors import InputError
from hsstm_mj.terrain import grid_numba as gk
from hsstm_mj.terrain.grid_numba import TerrainArrays

GROUND_PLANE = 0
GROUND_CLEATS = 1
GROUND_GRID = 2
#: numbers per box in the GROUND_CLEATS parameter vector
BOX_STRIDE = 8


def empty_terrain_arrays() -> TerrainArrays:
    """A minimal :class:`TerrainArrays` of the right numba type, for the analytic shapes."""
    pool = np.zeros((1, 1, 1))
    geom = np.zeros(gk.N_GEOM)
    geom[gk.G_SPACING] = 1.0
    geom[gk.G_NX] = 1
    geom[gk.G_NY] = 1
    geom[gk.G_TILE] = 1
    return TerrainArrays(np.full((1, 1), -1, dtype=np.int32), *([pool] * 9), geom)


@njit(cache=True, inline="always")
def _rounded_box_sdf(px, py, pz, cx, cy, c, s, hl, hw, hh, r):
    """Signed distance and outward normal of a box with edges rounded by ``r``.

    The box's footprint centre is ``(cx, cy)`` on ``z = 0`` (``pz`` is measured from the floor), its
    length axis makes ``(c, s) = (cos yaw, sin yaw)`` with world x; half sizes ``hl, hw, hh``.
    """
    dx = px - cx
    dy = py - cy
    lx = c * dx + s * dy
    ly = -s * dx + c * dy
    lz = pz - hh
    qx = abs(lx) - (hl - r)
    qy = abs(ly) - (hw - r)
    qz = abs(lz) - (hh - r)
    mx = max(qx, 0.0)
    my = max(qy, 0.0)
    mz = max(qz, 0.0)
    outer = math.sqrt(mx * mx + my * my + mz * mz)
    inner = min(max(qx, max(qy, qz)), 0.0)
    d = outer + inner - r
    if outer > 0.0:
        gx = mx / outer
        gy = my / outer
        gz = mz / outer
    else:
        gx = 0.0
        gy = 0.0
        gz = 0.0
        if qx >= qy and qx >= qz:
            gx = 1.0
        elif qy >= qz:
            gy = 1.0
        else:
            gz = 1.0
    gx = gx if lx >= 0.0 else -gx
    gy = gy if ly >= 0.0 else -gy
    gz = gz if lz >= 0.0 else -gz
    return d, c * gx - s * gy, s * gx + c * gy, gz


@njit(cache=True, inline="always")
def _plane(gpar, x, y, z):
    nx = gpar[3]
    ny = gpar[4]
    nz = gpar[5]
    return (x - gpar[0]) * nx + (y - gpar[1]) * ny + (z - gpar[2]) * nz, nx, ny, nz


@njit(cache=True, inline="always")
def _cleats(gpar, x, y, z):
    z0 = gpar[0]
    best = z - z0
    bx = 0.0
    by = 0.0
    bz = 1.0
    nb = int(gpar[1])
    for b in range(nb):
        o = 2 + BOX_STRIDE * b
        yaw = gpar[o + 2]
        d, gx, gy, gz = _rounded_box_sdf(x, y, z - z0, gpar[o], gpar[o + 1], math.cos(yaw),
                                         math.sin(yaw), 0.5 * gpar[o + 3], 0.5 * gpar[o + 4],
                                         0.5 * gpar[o + 5], gpar[o + 6])
        if d < best:
            best = d
            bx = gx
            by = gy
            bz = gz
    return best, bx, by, bz


@njit(cache=True, inline="always")
def _grid_arrays(directory, hpool, x0, y0, s, nx, ny, tile, x, y, z):
    h, dhdx, dhdy = gk.height_and_slope_arrays(directory, hpool, x0, y0, s, nx, ny, tile, x, y)
    inv = 1.0 / math.sqrt(1.0 + dhdx * dhdx + dhdy * dhdy)
    return (z - h) * inv, -dhdx * inv, -dhdy * inv, inv


@njit(cache=True)
def _grid(terrain, x, y, z):
    g = terrain.geom
    return _grid_arrays(terrain.directory, terrain.h, g[gk.G_X0], g[gk.G_Y0], g[gk.G_SPACING],
                        int(g[gk.G_NX]), int(g[gk.G_NY]), int(g[gk.G_TILE]), x, y, z)


@njit(cache=True)
def ground_query(code, gpar, terrain, x, y, z):
    """Signed gap [m] and outward unit normal of the ground at the point (x, y, z).

    Parameters
    ----------
    code : int
        :data:`GROUND_PLANE`, :data:`GROUND_CLEATS` or :data:`GROUND_GRID`.
    gpar : float64[:]
        Shape numbers (see the module docstring).
    terrain : TerrainArrays
        The grid for :data:`GROUND_GRID` (unused otherwise).

    Returns
    -------
    gap, nx, ny, nz : float
        ``gap < 0`` means the point is inside the ground. For the grid, a point over an unallocated
        tile gives NaN (the caller reports it).

    For many points prefer :func:`ground_query_points`: numba reference-counts every array of the
    terrain tuple at each call of a function that receives it, which costs ~0.2 us per call.
    """
    if code == GROUND_PLANE:
        return _plane(gpar, x, y, z)
    if code == GROUND_CLEATS:
        return _cleats(gpar, x, y, z)
    return _grid(terrain, x, y, z)


@njit(cache=True)
def ground_query_points(code, gpar, terrain, pts, n, out):
    """:func:`ground_query` for the first ``n`` rows of ``pts`` (columns x, y, z) into ``out``.

    ``out[k] = (gap, nx, ny, nz)``.
    """
    # the terrain tuple is unpacked once (not passed per point), the shape's query inlined
    directory = terrain.directory
    hpool = terrain.h
    geom = terrain.geom
    x0 = geom[gk.G_X0]
    y0 = geom[gk.G_Y0]
    s = geom[gk.G_SPACING]
    nx = int(geom[gk.G_NX])
    ny = int(geom[gk.G_NY])
    tile = int(geom[gk.G_TILE])
    for k in range(n):
        if code == GROUND_PLANE:
            q = _plane(gpar, pts[k, 0], pts[k, 1], pts[k, 2])
        elif code == GROUND_CLEATS:
            q = _cleats(gpar, pts[k, 0], pts[k, 1], pts[k, 2])
        else:
            q = _grid_arrays(directory, hpool, x0, y0, s, nx, ny, tile, pts[k, 0], pts[k, 1],
                             pts[k, 2])
        for c in range(4):
            out[k, c] = q[c]


class GroundShape:
    """An analytic rigid ground: a code, its parameter vector and NumPy queries.

    Build with :meth:`flat`, :meth:`plane` or :meth:`cleats`. It offers ``height_and_normal(x, y)``
    like the terrain grid, so code written for either works with both.
    """

    def __init__(self, code: int, params: np.ndarray, description: str = ""):
        self.code = int(code)
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.description = description
        self._dummy = empty_terrain_arrays()

    @classmethod
    def flat(cls, height_m: float = 0.0) -> "GroundShape":
        """Horizontal plane ``z = height_m``."""
        return cls(GROUND_PLANE, np.array([0.0, 0.0, height_m, 0.0, 0.0, 1.0]), "flat")

    @classmethod
    def plane(cls, point, normal) -> "GroundShape":
        """Plane through ``point`` with (normalised) ``normal``; normal must point up (n_z > 0)."""
        n = np.asarray(normal, dtype=float)
        norm = np.linalg.norm(n)
        if not (norm > 0 and n[2] / norm > 0.05):
            raise InputError("plane normal must point upwards (n_z > 0.05 |n|)", key="normal",
                             value=list(n))
        return cls(GROUND_PLANE, np.concatenate([np.asarray(point, float), n / norm]), "plane")

    @classmethod
    def cleats(cls, boxes, floor_height_m: float = 0.0) -> "GroundShape":
        """Horizontal floor plus boxes; each box a dict with ``x, y, yaw_rad, length, width, height,
        edge_radius`` [m, rad] (``edge_radius`` < half the smallest size)."""
        vals = [floor_height_m, float(len(boxes))]
        for i, b in enumerate(boxes):
            try:
                row = [float(b["x"]), float(b["y"]), float(b.get("yaw_rad", 0.0)), float(b["length"]),
                       float(b["width"]), float(b["height"]), float(b.get("edge_radius", 0.0)), 0.0]
            except KeyError as exc:
                raise InputError("cleat box is missing a key", key=f"boxes[{i}].{exc.args[0]}",
                                 allowed="x, y, yaw_rad, length, width, height, edge_radius") from None
            if min(row[3:6]) <= 0:
                raise InputError("cleat sizes must be positive", key=f"boxes[{i}]", value=row[3:6])
            if not (0.0 <= row[6] < 0.5 * min(row[3:6])):
                raise InputError("edge radius must be below half the smallest box size",
                                 key=f"boxes[{i}].edge_radius", value=row[6],
                                 allowed=f"0 <= r < {0.5 * min(row[3:6])}")
            vals += row
        return cls(GROUND_CLEATS, np.array(vals), f"{len(boxes)} cleat(s)")

    def query(self, points: np.ndarray) -> np.ndarray:
        """``(N, 4)`` array of ``gap, nx, ny, nz`` at ``(N, 3)`` points."""
        pts = np.ascontiguousarray(np.atleast_2d(points), dtype=np.float64)
        out = np.empty((pts.shape[0], 4))
        ground_query_points(self.code, self.params, self._dummy, pts, pts.shape[0], out)
        return out

    def height_and_normal(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Surface height and normal seen from above at (x, y) (vertical ray from high up)."""
        x = np.atleast_1d(np.asarray(x, float))
        y = np.atleast_1d(np.asarray(y, float))
        if self.code == GROUND_PLANE:
            p, n = self.params[:3], self.params[3:6]
            z = p[2] - (n[0] * (x - p[0]) + n[1] * (y - p[1])) / n[2]
            return z, np.tile(n, (x.size, 1))
        z = np.full(x.shape, self.params[0] + 10.0)
        for _ in range(400):  # sphere tracing downwards: safe because the gap is a distance bound
            q = self.query(np.column_stack([x, y, z]))
            if np.all(q[:, 0] < 1e-10):
                break
            z = z - q[:, 0]
        q = self.query(np.column_stack([x, y, z]))
        return z, q[:, 1:4]


def flat_plane_of(terrain) -> "GroundShape | None":
    """The plane of a rigid terrain grid built with one height
    (:attr:`hsstm_mj.terrain.grid.TerrainGrid.constant_height`), else ``None``.

    The grid's query there is the bilinear interpolation of that one height, normal ``+z``: the
    plane gives the same gap and normal without allocating tiles or interpolating (the HSSTM tire
    uses it on flat rigid ground, :meth:`hsstm_mj.tire.model.HsstmTire._ground`).
    """
    height = getattr(terrain, "constant_height", None)
    return None if height is None else GroundShape.flat(height)


def resolve_ground(terrain, near_point=None) -> tuple[int, np.ndarray, TerrainArrays]:
    """Turn a ``terrain`` argument into ``(code, gpar, terrain_arrays)`` for :func:`ground_query`.

    Accepted: a :class:`GroundShape`; a :class:`hsstm_mj.terrain.grid.TerrainGrid` (anything with an
    ``arrays()`` method returning :class:`TerrainArrays`); any object with
    ``height_and_normal(x, y)``, approximated by its tangent plane at ``near_point`` (x, y of the
    contact region; re-evaluated by the caller every step).
    """
    if isinstance(terrain, GroundShape):
        return terrain.code, terrain.params, terrain._dummy
    if hasattr(terrain, "arrays") and callable(terrain.arrays):
        return GROUND_GRID, np.zeros(1), terrain.arrays()
    if hasattr(terrain, "height_and_normal"):
        if near_point is None:
            raise InputError("a height_and_normal terrain needs the contact region's position",
                             key="near_point")
        h, n = terrain.height_and_normal(np.array([near_point[0]]), np.array([near_point[1]]))
        n = np.asarray(n, float).reshape(-1, 3)[0]
        p = np.array([near_point[0], near_point[1], float(np.ravel(h)[0])])
        return GROUND_PLANE, np.concatenate([p, n / np.linalg.norm(n)]), empty_terrain_arrays()
    raise InputError("unsupported terrain object for the HSSTM tire", key="terrain",
                     value=type(terrain).__name__,
                     allowed="GroundShape, TerrainGrid, or an object with height_and_normal(x, y)")
