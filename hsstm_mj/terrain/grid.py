"""Deformable (or rigid) terrain on a regular, sparsely stored grid — SPEC section 2.

Storage grows with the area actually touched: the grid is cut into square tiles of ``T x T`` nodes;
a dense ``int32`` directory (one entry per tile, a few bytes per square metre at 1 cm spacing) maps a
tile to its slot in the field pools, and a tile's node arrays are allocated only when a body first
comes near it (:meth:`TerrainGrid.ensure_region`). A step therefore costs what the loaded patch costs,
whatever the terrain's extent.

Untouched nodes keep their *initial* height, given as a constant, an analytic function
``f(x, y) -> z`` (vectorised NumPy) or an array (in memory or a ``.npy`` file); tiles are initialised
from it when allocated. Rigid ground is the same grid with ``deformable=False``: heights are queried
but never changed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from hsstm_mj.errors import InputError
from hsstm_mj.soil.layout import N_PARAMS
from hsstm_mj.terrain import grid_numba as gk
from hsstm_mj.terrain.grid_numba import TerrainArrays

FIELDS = ("z0", "h", "zu", "pu", "flag", "p", "jx", "jy", "jz")
#: bytes of one node across all fields (float64 each)
BYTES_PER_NODE = 8 * len(FIELDS)
STATE_FORMAT = "hsstm-terrain-1"


@dataclass(frozen=True)
class GridSpec:
    """Immutable geometry of a terrain grid.

    Attributes
    ----------
    x_min_m, y_min_m : position of node (0, 0) [m]
    length_x_m, length_y_m : extent [m]
    spacing_m : node spacing [m]
    tile_nodes : nodes per tile edge
    """

    x_min_m: float
    y_min_m: float
    length_x_m: float
    length_y_m: float
    spacing_m: float
    tile_nodes: int = 32

    def __post_init__(self):
        for key in ("length_x_m", "length_y_m", "spacing_m"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError("must be a positive finite number", source="terrain", key=key, value=v,
                                 allowed="> 0")
        if self.spacing_m > min(self.length_x_m, self.length_y_m):
            raise InputError("spacing larger than the terrain", source="terrain", key="spacing_m",
                             value=self.spacing_m, allowed=f"<= {min(self.length_x_m, self.length_y_m)}")
        if not (4 <= int(self.tile_nodes) <= 1024):
            raise InputError("tile size out of range", source="terrain", key="tile_nodes",
                             value=self.tile_nodes, allowed="4 .. 1024")

    @property
    def nx(self) -> int:
        return int(round(self.length_x_m / self.spacing_m)) + 1

    @property
    def ny(self) -> int:
        return int(round(self.length_y_m / self.spacing_m)) + 1

    @property
    def n_tiles(self) -> tuple[int, int]:
        t = self.tile_nodes
        return (self.nx + t - 1) // t, (self.ny + t - 1) // t


class TerrainGrid:
    """A terrain height field with per-node soil history, stored in tiles.

    Parameters
    ----------
    spec : GridSpec
        Geometry.
    soil : SoilParams or None
        Soil of a deformable terrain (``None`` for rigid ground).
    deformable : bool
        ``False`` gives rigid ground (heights never change).
    initial_height : float, callable or ndarray or path
        Constant height [m], a vectorised ``f(x, y)`` [m], an ``(nx, ny)`` array of node heights, or the
        path of a ``.npy`` file holding one.
    """

    def __init__(self, spec: GridSpec, soil=None, *, deformable: bool = True,
                 initial_height: float | Callable | np.ndarray | str | Path = 0.0):
        if deformable and soil is None:
            raise InputError("a deformable terrain needs a soil", source="terrain", key="soil",
                             allowed="a soil name from `hsstm list`")
        self.spec = spec
        self.soil = soil
        self.deformable = bool(deformable)
        self._soil_vec = soil.packed() if soil is not None else np.zeros(N_PARAMS)
        self._base_const: float | None = None
        self._base_func: Callable | None = None
        self._base_array: np.ndarray | None = None
        self._set_base(initial_height)
        ntx, nty = spec.n_tiles
        self._directory = np.full((ntx, nty), -1, dtype=np.int32)
        self._n_alloc = 0
        t = spec.tile_nodes
        self._pools = {f: np.zeros((0, t, t)) for f in FIELDS}
        self._geom = np.zeros(gk.N_GEOM)
        self._geom[gk.G_X0] = spec.x_min_m
        self._geom[gk.G_Y0] = spec.y_min_m
        self._geom[gk.G_SPACING] = spec.spacing_m
        self._geom[gk.G_NX] = spec.nx
        self._geom[gk.G_NY] = spec.ny
        self._geom[gk.G_TILE] = t
        self._geom[gk.G_DEFORMABLE] = 1.0 if self.deformable else 0.0
        self._arrays: TerrainArrays | None = None
        self._last_region: tuple | None = None
        #: ``(x_lo, x_hi, y_lo, y_hi)`` [m]: a request of :meth:`ensure_region` within these lies in
        #: the tiles of ``_last_region`` (one node of margin to the floor / ceil of the full check)
        self._last_region_inner_m: tuple | None = None
        #: what :meth:`ensure_region` needs of the spec every step: node (0, 0) [m], 1 / spacing
        #: [1/m], the last node indices and the tile size
        self._region_geometry = (spec.x_min_m, spec.y_min_m, 1.0 / spec.spacing_m, spec.nx - 1,
                                 spec.ny - 1, t)
        #: highest initial height of any allocated node [m] (bounds contact searches)
        self.z0_max = -math.inf if self._base_const is None else self._base_const
        self.version = 0  # bumped whenever heights change (for hfield mirrors)

    # ------------------------------------------------------------------ base height
    def _set_base(self, initial_height):
        spec = self.spec
        if isinstance(initial_height, (str, Path)):
            path = Path(initial_height)
            try:
                initial_height = np.load(path)
            except (OSError, ValueError) as exc:
                raise InputError(f"cannot read height array: {exc}", source=str(path),
                                 key="initial_height") from exc
        if callable(initial_height):
            self._base_func = initial_height
        elif np.ndim(initial_height) == 0:
            v = float(initial_height)
            if not math.isfinite(v):
                raise InputError("initial height must be finite", source="terrain", key="initial_height",
                                 value=v)
            self._base_const = v
        else:
            arr = np.asarray(initial_height, dtype=float)
            if arr.shape != (spec.nx, spec.ny):
                raise InputError("height array has the wrong shape", source="terrain",
                                 key="initial_height", value=arr.shape,
                                 allowed=f"(nx, ny) = ({spec.nx}, {spec.ny})")
            if not np.all(np.isfinite(arr)):
                raise InputError("height array contains non-finite values", source="terrain",
                                 key="initial_height")
            self._base_array = arr

    def base_height_nodes(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Initial height of nodes (i, j) [m] (no allocation)."""
        if self._base_const is not None:
            return np.full(np.shape(i), self._base_const)
        if self._base_array is not None:
            return self._base_array[i, j]
        x = self.spec.x_min_m + np.asarray(i) * self.spec.spacing_m
        y = self.spec.y_min_m + np.asarray(j) * self.spec.spacing_m
        z = np.asarray(self._base_func(x, y), dtype=float)
        if z.shape != np.shape(x) or not np.all(np.isfinite(z)):
            raise InputError("initial height function must return finite values of the input shape",
                             source="terrain", key="initial_height")
        return z

    # ------------------------------------------------------------------ storage
    @property
    def n_tiles_allocated(self) -> int:
        return self._n_alloc

    @property
    def nbytes_allocated(self) -> int:
        """Bytes held by node data (pool capacity) plus the tile directory."""
        return sum(a.nbytes for a in self._pools.values()) + self._directory.nbytes

    def _grow(self, needed: int):
        cap = self._pools["z0"].shape[0]
        if needed <= cap:
            return
        new_cap = max(needed, 2 * cap, 4)
        t = self.spec.tile_nodes
        for f in FIELDS:
            new = np.zeros((new_cap, t, t))
            new[:cap] = self._pools[f]
            self._pools[f] = new
        self._arrays = None

    def _allocate_tiles(self, tiles: list[tuple[int, int]]):
        if not tiles:
            return
        self._grow(self._n_alloc + len(tiles))
        t = self.spec.tile_nodes
        li, lj = np.meshgrid(np.arange(t), np.arange(t), indexing="ij")
        for ti, tj in tiles:
            slot = self._n_alloc
            i = np.minimum(ti * t + li, self.spec.nx - 1)
            j = np.minimum(tj * t + lj, self.spec.ny - 1)
            z = self.base_height_nodes(i, j)
            self._pools["z0"][slot] = z
            self.z0_max = max(self.z0_max, float(z.max()))
            self._pools["h"][slot] = z
            for f in FIELDS[2:]:
                self._pools[f][slot] = 0.0
            self._directory[ti, tj] = slot
            self._n_alloc += 1

    def ensure_region(self, x_min: float, x_max: float, y_min: float, y_max: float) -> None:
        """Allocate every tile that holds a node in the rectangle (clamped to the grid).

        Cheap when called every step: a request well inside the last allocated block of tiles
        returns after four comparisons, one whose tiles lie inside it after a few integer
        operations.
        """
        inner = self._last_region_inner_m
        if inner is not None and x_min >= inner[0] and x_max <= inner[1] and y_min >= inner[2] \
                and y_max <= inner[3]:
            return
        x0, y0, inv, i_last, j_last, t = self._region_geometry
        i0 = max(0, math.floor((x_min - x0) * inv) - 1)
        i1 = min(i_last, math.ceil((x_max - x0) * inv) + 1)
        j0 = max(0, math.floor((y_min - y0) * inv) - 1)
        j1 = min(j_last, math.ceil((y_max - y0) * inv) + 1)
        if i1 < i0 or j1 < j0:
            return
        ti0, ti1, tj0, tj1 = i0 // t, i1 // t, j0 // t, j1 // t
        last = self._last_region
        if last is not None and ti0 >= last[0] and ti1 <= last[1] and tj0 >= last[2] \
                and tj1 <= last[3]:
            return
        sub = self._directory[ti0:ti1 + 1, tj0:tj1 + 1]
        if sub.min() < 0:
            missing = np.argwhere(sub < 0)
            self._allocate_tiles([(int(a) + ti0, int(b) + tj0) for a, b in missing])
        self._last_region = (ti0, ti1, tj0, tj1)
        h = self.spec.spacing_m
        # a block at an edge of the grid takes any request beyond it (clamped to the edge tile)
        self._last_region_inner_m = (
            -math.inf if ti0 == 0 else x0 + (ti0 * t + 2) * h,
            math.inf if ti1 == i_last // t else x0 + ((ti1 + 1) * t - 3) * h,
            -math.inf if tj0 == 0 else y0 + (tj0 * t + 2) * h,
            math.inf if tj1 == j_last // t else y0 + ((tj1 + 1) * t - 3) * h)

    @property
    def constant_height(self) -> float | None:
        """Height of every node [m] of a rigid grid built with one number (it stays flat); None
        for a deformable grid or a varying initial height."""
        return None if self.deformable else self._base_const

    def allocated_block(self) -> tuple[int, int, int, int] | None:
        """Tile block ``(ti0, ti1, tj0, tj1)`` of the last :meth:`ensure_region` call that allocated
        (requests inside it return at once), or ``None`` before the first."""
        return self._last_region

    def arrays(self) -> TerrainArrays:
        """The kernel view (re-fetch after :meth:`ensure_region`: pools may have been reallocated)."""
        if self._arrays is None:
            n = max(self._pools["z0"].shape[0], 0)
            self._arrays = TerrainArrays(self._directory, *(self._pools[f][:n] for f in FIELDS),
                                         self._geom)
        return self._arrays

    @property
    def soil_vector(self) -> np.ndarray:
        return self._soil_vec

    def contains(self, x_min, x_max, y_min, y_max) -> bool:
        s = self.spec
        return (x_min >= s.x_min_m and y_min >= s.y_min_m and x_max <= s.x_min_m + s.length_x_m
                and y_max <= s.y_min_m + s.length_y_m)

    # ------------------------------------------------------------------ queries
    def node_field(self, name: str, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Field ``name`` at nodes (i, j) without allocating (untouched nodes: initial state)."""
        if name not in FIELDS:
            raise InputError("unknown terrain field", key=name, allowed=", ".join(FIELDS))
        i = np.clip(np.asarray(i, dtype=np.int64), 0, self.spec.nx - 1)
        j = np.clip(np.asarray(j, dtype=np.int64), 0, self.spec.ny - 1)
        t = self.spec.tile_nodes
        slot = self._directory[i // t, j // t]
        out = np.empty(np.broadcast(i, j).shape)
        have = slot >= 0
        if np.any(have):
            out[have] = self._pools[name][slot[have], (i % t)[have], (j % t)[have]]
        if np.any(~have):
            if name in ("z0", "h"):
                out[~have] = self.base_height_nodes(i[~have], j[~have])
            else:
                out[~have] = 0.0
        return out

    def height(self, x, y) -> np.ndarray:
        """Current surface height at points (bilinear) [m]; never allocates."""
        return self.height_and_normal(x, y)[0]

    def height_and_normal(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear height [m] and unit ground normal (SPEC (162)) at points; never allocates.

        Points whose surrounding nodes are allocated go through the numba kernel
        (:func:`~hsstm_mj.terrain.grid_numba.height_and_normal_points`, microseconds); the others
        are evaluated from the initial-height description in NumPy.
        """
        x = np.ascontiguousarray(np.atleast_1d(np.asarray(x, dtype=float)))
        y = np.ascontiguousarray(np.atleast_1d(np.asarray(y, dtype=float)))
        h = np.empty(x.shape)
        n = np.empty(x.shape + (3,))
        if self._n_alloc and x.ndim == 1:
            gk.height_and_normal_points(self.arrays(), x, y, h, n)
            missing = np.isnan(h)
            if not missing.any():
                return h, n
            h[missing], n[missing] = self._height_and_normal_numpy(x[missing], y[missing])
            return h, n
        return self._height_and_normal_numpy(x, y)

    def _height_and_normal_numpy(self, x, y):
        s = self.spec
        u = (x - s.x_min_m) / s.spacing_m
        v = (y - s.y_min_m) / s.spacing_m
        i = np.floor(u).astype(np.int64)
        j = np.floor(v).astype(np.int64)
        fu, fv = u - i, v - j
        h00 = self.node_field("h", i, j)
        h10 = self.node_field("h", i + 1, j)
        h01 = self.node_field("h", i, j + 1)
        h11 = self.node_field("h", i + 1, j + 1)
        h = h00 * (1 - fu) * (1 - fv) + h10 * fu * (1 - fv) + h01 * (1 - fu) * fv + h11 * fu * fv
        dhdx = ((h10 - h00) * (1 - fv) + (h11 - h01) * fv) / s.spacing_m
        dhdy = ((h01 - h00) * (1 - fu) + (h11 - h10) * fu) / s.spacing_m
        n = np.stack((-dhdx, -dhdy, np.ones_like(h)), axis=-1)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        return h, n

    def sample(self, name: str, x_min, x_max, y_min, y_max, spacing_m=None):
        """Node values of a field on a window: returns ``(xs, ys, values[ix, iy])``; never allocates."""
        s = self.spec
        step = max(1, int(round((spacing_m or s.spacing_m) / s.spacing_m)))
        i0 = max(0, int(math.floor((x_min - s.x_min_m) / s.spacing_m)))
        i1 = min(s.nx - 1, int(math.ceil((x_max - s.x_min_m) / s.spacing_m)))
        j0 = max(0, int(math.floor((y_min - s.y_min_m) / s.spacing_m)))
        j1 = min(s.ny - 1, int(math.ceil((y_max - s.y_min_m) / s.spacing_m)))
        ii = np.arange(i0, i1 + 1, step)
        jj = np.arange(j0, j1 + 1, step)
        I, J = np.meshgrid(ii, jj, indexing="ij")
        return s.x_min_m + ii * s.spacing_m, s.y_min_m + jj * s.spacing_m, self.node_field(name, I, J)

    def sinkage_map(self, x_min, x_max, y_min, y_max, spacing_m=None):
        """Rut depth ``z0 - h`` on a window [m] (positive = below the initial surface)."""
        xs, ys, z0 = self.sample("z0", x_min, x_max, y_min, y_max, spacing_m)
        _, _, h = self.sample("h", x_min, x_max, y_min, y_max, spacing_m)
        return xs, ys, z0 - h

    def apply_pressure(self, x, y, pressure, b_m: float, r_eq_m: float | None = None,
                       d_h_m: float | None = None) -> None:
        """Impose a normal-pressure field [Pa] at points (x, y): each point's nearest node sinks to
        the depth at which its soil (with its history, SPEC (157)/(158)) carries that pressure; zero
        pressure releases a node to its plastic rut. For tire models that compute their own contact
        pressure and want the terrain to keep the rut. ``b_m`` (and the loading radius / hydraulic
        diameter, default ``b_m`` and ``2 b_m``) is the loaded-area geometry of the soil law."""
        if not self.deformable:
            raise InputError("rigid ground does not take a pressure field", source="terrain",
                             key="deformable", value=False)
        x = np.ascontiguousarray(np.atleast_1d(x), dtype=float)
        y = np.ascontiguousarray(np.atleast_1d(y), dtype=float)
        pr = np.ascontiguousarray(np.broadcast_to(np.asarray(pressure, float), x.shape))
        if np.any(~np.isfinite(pr)) or np.any(pr < 0):
            raise InputError("pressure must be finite and >= 0", source="terrain", key="pressure")
        s = self.spec
        ii = np.rint((x - s.x_min_m) / s.spacing_m).astype(np.int64)
        jj = np.rint((y - s.y_min_m) / s.spacing_m).astype(np.int64)
        inside = (ii >= 0) & (ii < s.nx) & (jj >= 0) & (jj < s.ny)
        if not np.all(inside):
            raise InputError("pressure points outside the terrain", source="terrain", key="x, y")
        self.ensure_region(x.min(), x.max(), y.min(), y.max())
        gk.apply_pressure_nodes(self.arrays(), self._soil_vec, ii, jj, pr, b_m,
                                r_eq_m if r_eq_m is not None else b_m,
                                d_h_m if d_h_m is not None else 2 * b_m)
        self.version += 1

    # ------------------------------------------------------------------ persistence
    def save_state(self, path: str | Path) -> None:
        """Write the touched tiles and the geometry to an ``.npz`` (atomic replace)."""
        path = Path(path)
        slots = self._directory[self._directory >= 0]
        order = np.argsort(slots)
        tiles = np.argwhere(self._directory >= 0)[order]
        data = {f"field_{f}": self._pools[f][:self._n_alloc] for f in FIELDS}
        s = self.spec
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez(fh, format=np.array(STATE_FORMAT), tiles=tiles.astype(np.int64),
                     spec=np.array([s.x_min_m, s.y_min_m, s.length_x_m, s.length_y_m, s.spacing_m,
                                    s.tile_nodes]), deformable=np.array(self.deformable),
                     soil=self._soil_vec, **data)
        tmp.replace(path)

    def load_state(self, path: str | Path) -> None:
        """Restore tiles saved by :meth:`save_state` into this (same-geometry) grid."""
        path = Path(path)
        try:
            with np.load(path) as z:
                if str(z["format"]) != STATE_FORMAT:
                    raise InputError("not a terrain state file", source=str(path), key="format",
                                     value=str(z["format"]), allowed=STATE_FORMAT)
                spec = z["spec"]
                s = self.spec
                mine = np.array([s.x_min_m, s.y_min_m, s.length_x_m, s.length_y_m, s.spacing_m,
                                 s.tile_nodes])
                if not np.array_equal(spec, mine):
                    raise InputError("terrain state geometry differs from this terrain",
                                     source=str(path), key="spec", value=spec.tolist(),
                                     allowed=str(mine.tolist()))
                tiles = z["tiles"]
                fields = {f: z[f"field_{f}"] for f in FIELDS}
        except (OSError, KeyError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"cannot read terrain state: {exc}", source=str(path)) from exc
        self._directory[:] = -1
        self._n_alloc = 0
        self._pools = {f: np.zeros((0, s.tile_nodes, s.tile_nodes)) for f in FIELDS}
        self._grow(len(tiles))
        for f in FIELDS:
            self._pools[f][:len(tiles)] = fields[f]
        for slot, (ti, tj) in enumerate(tiles):
            self._directory[ti, tj] = slot
        self._n_alloc = len(tiles)
        self._last_region = None
        self._last_region_inner_m = None
        if len(tiles):
            self.z0_max = max(self.z0_max, float(fields["z0"].max()))
        self._arrays = None
        self.version += 1


def make_terrain(config: dict, soil=None, *, source: str = "terrain") -> TerrainGrid:
    """Build a terrain from a scenario's ``[terrain]`` table (keys in SI, see docs/terrain.md).

    Keys: ``x_min_m``, ``y_min_m``, ``length_x_m``, ``length_y_m``, ``spacing_m``, ``tile_nodes``,
    ``deformable``, ``initial_height`` (``"flat"``, a number, or the path of a ``.npy`` file),
    ``height_m`` (the flat height).
    """
    spec = GridSpec(x_min_m=float(config["x_min_m"]), y_min_m=float(config["y_min_m"]),
                    length_x_m=float(config["length_x_m"]), length_y_m=float(config["length_y_m"]),
                    spacing_m=float(config["spacing_m"]), tile_nodes=int(config.get("tile_nodes", 32)))
    init = config.get("initial_height", "flat")
    if init == "flat":
        init = float(config.get("height_m", 0.0))
    return TerrainGrid(spec, soil, deformable=bool(config.get("deformable", True)), initial_height=init)
