"""Ground shapes, the ground selection, and the TireModel interface of HsstmTire.

References: analytic distances (plane, box faces and rounded edges); the terrain grid's own bilinear
height for a tilted plane (exact for a plane); state save / restore must reproduce a run bit for bit.
"""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hsstm_mj.coupling.interface import TireOutput, WheelState
from hsstm_mj.errors import InputError
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.tire.ground_shapes import GROUND_GRID, GroundShape, resolve_ground
from hsstm_mj.tire.model import HsstmTire


def test_plane_and_cleat_distances():
    g = GroundShape.plane([0, 0, 0.1], [0, 0.6, 0.8])
    q = g.query(np.array([[1.0, 0.0, 1.1]]))[0]
    assert q[0] == pytest.approx(0.8) and np.allclose(q[1:], [0, 0.6, 0.8])
    c = GroundShape.cleats([dict(x=1.0, y=0.0, length=0.4, width=7.0, height=0.035,
                                 edge_radius=0.005)])
    pts = np.array([[0.0, 0.0, 0.2],        # over the floor
                    [1.0, 0.0, 0.1],        # over the cleat top
                    [1.21, 0.0, 0.02],      # 1 cm behind the cleat's rear face
                    [1.2 + 0.01, 0.0, 0.035 + 0.01]])   # off the rounded rear top edge
    q = c.query(pts)
    assert q[0, 0] == pytest.approx(0.2)
    assert q[1, 0] == pytest.approx(0.065)
    assert q[2, 0] == pytest.approx(0.01) and np.allclose(q[2, 1:], [1, 0, 0])
    r = 0.005
    centre = np.array([1.2 - r, 0.035 - r])
    exp = np.hypot(*(np.array([1.21, 0.045]) - centre)) - r
    assert q[3, 0] == pytest.approx(exp)
    h, n = c.height_and_normal([0.5, 1.0], [0.0, 0.0])
    assert h == pytest.approx([0.0, 0.035], abs=1e-9)


def test_terrain_grid_is_selected_and_queried():
    grid = TerrainGrid(GridSpec(-2, -2, 4, 4, 0.05), None, deformable=False,
                       initial_height=lambda x, y: 0.1 * x)
    grid.ensure_region(-1, 1, -1, 1)
    code, gpar, arr = resolve_ground(grid)
    assert code == GROUND_GRID
    shape = GroundShape(code, gpar)
    shape._dummy = arr
    q = shape.query(np.array([[0.3, 0.2, 0.5]]))[0]
    n = np.array([-0.1, 0.0, 1.0]) / math.sqrt(1.01)
    assert np.allclose(q[1:], n)
    assert q[0] == pytest.approx((0.5 - 0.03) * n[2])


def test_height_and_normal_object_gives_the_tangent_plane():
    class Slope:
        def height_and_normal(self, x, y):
            return 0.2 * np.asarray(x), np.tile([-0.2, 0, 1.0] / np.sqrt(1.04), (len(x), 1))
    code, gpar, _ = resolve_ground(Slope(), near_point=np.array([1.0, 0.0, 0.0]))
    assert gpar[2] == pytest.approx(0.2)
    with pytest.raises(InputError):
        resolve_ground(object())


def _wheel(t, z, v=8.0, R0=0.40295):
    om = v / (R0 - 0.01)
    return WheelState(np.array([v * t, 0.0, z]), Rotation.from_rotvec([0, om * t, 0]).as_matrix(),
                      np.array([v, 0.0, 0.0]), np.array([0.0, om, 0.0]), time=t)


def test_step_output_and_state_roundtrip(ltx):
    t = HsstmTire(ltx)
    g = GroundShape.flat(0.0)
    z = ltx.unloaded_radius - 0.015
    t.reset(_wheel(0.0, z), g)
    for k in range(60):
        out = t.step(_wheel(k * 1e-3, z), g, 1e-3)
    assert isinstance(out, TireOutput) and out.in_contact
    assert out.force_world[2] > 1000.0 and out.patch_area_m2 > 0.0
    assert out.contact_centre[2] == pytest.approx(0.0, abs=2e-3)
    assert 0.38 < t.effective_radius_m < ltx.unloaded_radius
    assert out.scalars()["substeps"] == t.substeps(1e-3)
    saved = t.get_state()
    ref = [t.step(_wheel((60 + k) * 1e-3, z), g, 1e-3).force_world.copy() for k in range(10)]
    t.set_state(saved)
    again = [t.step(_wheel((60 + k) * 1e-3, z), g, 1e-3).force_world.copy() for k in range(10)]
    assert np.array_equal(np.array(ref), np.array(again))
    with pytest.raises(InputError):
        t.set_state({"x": np.zeros(3)})


def test_flat_rigid_grid_is_its_plane_without_tiles(ltx):
    """A rigid grid built with one height is queried as that plane: no tiles allocated, and the
    tire on it gives the forces of the tire on a grid that interpolates the same height node by
    node (reference: the grid's bilinear query of one height, which differs from it by round-off
    only: forces within 1e-9 of the largest, measured 4e-11 N on 8 kN) and bit for bit those on
    ``GroundShape.flat`` (the same query)."""
    spec = GridSpec(-1, -1, 3, 2, 0.01)
    flat = TerrainGrid(spec, None, deformable=False, initial_height=0.02)
    interpolated = TerrainGrid(spec, None, deformable=False,
                               initial_height=lambda x, y: np.full(np.shape(x), 0.02))
    assert flat.constant_height == 0.02 and interpolated.constant_height is None
    z = ltx.unloaded_radius - 0.015 + 0.02
    forces = []
    for ground in (flat, interpolated, GroundShape.flat(0.02)):
        t = HsstmTire(ltx)
        t.reset(_wheel(0.0, z), ground)
        forces.append(np.array([t.step(_wheel(k * 1e-3, z), ground, 1e-3).force_world
                                for k in range(30)]))
    assert forces[0][-1, 2] > 1000.0
    assert np.abs(forces[0] - forces[1]).max() < 1e-9 * np.abs(forces[1]).max()
    assert np.array_equal(forces[0], forces[2])
    assert flat.n_tiles_allocated == 0 and interpolated.n_tiles_allocated > 0
