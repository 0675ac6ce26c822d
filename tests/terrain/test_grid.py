"""Terrain grid: sparse storage, bilinear queries and normals, persistence, hfield mirroring.

References: exact bilinear reproduction of a plane (bilinear interpolation is exact for functions
linear in x and y, so only rounding is allowed), analytic normals of a plane (SPEC (162)), byte counts
of the allocated pools versus the dense equivalent.
"""
import numpy as np
import pytest

from hsstm_mj.errors import InputError
from hsstm_mj.soil.params import load_soil
from hsstm_mj.terrain.grid import BYTES_PER_NODE, GridSpec, TerrainGrid
from hsstm_mj.terrain.grid_numba import height_and_normal_points, load_flat_punch


def plane(x, y):
    return 0.02 * x - 0.05 * y + 0.1


def test_million_node_terrain_allocates_only_touched_tiles():
    # 10 m x 10 m at 1 cm = 1001 x 1001 nodes; touch a 1 m x 1 m patch = 1 % of the area
    spec = GridSpec(0.0, 0.0, 10.0, 10.0, 0.01, tile_nodes=32)
    ter = TerrainGrid(spec, load_soil("loose_sand_t10"))
    dense = spec.nx * spec.ny * BYTES_PER_NODE
    assert ter.nbytes_allocated < 0.001 * dense  # only the directory
    ter.ensure_region(4.5, 5.5, 4.5, 5.5)
    # tiles are 32 x 32 nodes: the 1 m patch plus tile rounding covers at most (100+2*32)^2 nodes,
    # and the pool capacity may double once beyond what is needed
    used = ter.n_tiles_allocated * 32 * 32
    assert used <= (100 + 64 + 2) ** 2
    assert ter.nbytes_allocated < 0.07 * dense


def test_region_requests_inside_the_last_block_allocate_what_a_fresh_grid_would():
    # the early exit of ensure_region (a request within the last block less a node of margin)
    # must never skip a tile: the same requests on a grid whose early exit is disabled before
    # each call allocate the same tiles; the requests drift in every direction, into unallocated
    # ground and beyond the grid's edges
    spec = GridSpec(-1.0, -1.5, 6.0, 3.0, 0.02, tile_nodes=8)
    fast, full = (TerrainGrid(spec, load_soil("loose_sand_t10")) for _ in range(2))
    rng = np.random.default_rng(3)
    centre = np.array([2.0, 0.0])
    for k in range(1500):
        if k % 60 == 0:
            drift = rng.uniform(-0.03, 0.03, 2)
        centre += drift
        drift[(centre < [-1.5, -2.0]) | (centre > [5.5, 2.0])] *= -1.0
        half = rng.uniform(0.1, 0.4)
        x, y = centre
        fast.ensure_region(x - half, x + half, y - half, y + half)
        full._last_region_inner_m = None
        full.ensure_region(x - half, x + half, y - half, y + half)
        assert np.array_equal(fast._directory >= 0, full._directory >= 0), (k, x, y)
    assert fast.n_tiles_allocated == full.n_tiles_allocated > 0


def test_bilinear_height_and_normal_exact_on_a_plane():
    spec = GridSpec(-1.0, -1.0, 2.0, 2.0, 0.05)
    ter = TerrainGrid(spec, None, deformable=False, initial_height=plane)
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.9, 0.9, 200)
    y = rng.uniform(-0.9, 0.9, 200)
    h, n = ter.height_and_normal(x, y)
    np.testing.assert_allclose(h, plane(x, y), atol=1e-12)
    expected = np.array([-0.02, 0.05, 1.0]) / np.linalg.norm([-0.02, 0.05, 1.0])
    np.testing.assert_allclose(n, np.broadcast_to(expected, n.shape), atol=1e-12)
    # the numba query gives the same after allocation
    ter.ensure_region(-1, 1, -1, 1)
    out_h, out_n = np.empty(200), np.empty((200, 3))
    height_and_normal_points(ter.arrays(), x, y, out_h, out_n)
    np.testing.assert_allclose(out_h, h, atol=1e-12)
    np.testing.assert_allclose(out_n, n, atol=1e-12)


def test_unallocated_numba_query_is_nan_not_silent():
    spec = GridSpec(0.0, 0.0, 5.0, 5.0, 0.05)
    ter = TerrainGrid(spec, None, deformable=False, initial_height=plane)
    out_h, out_n = np.empty(1), np.empty((1, 3))
    height_and_normal_points(ter.arrays(), np.array([2.5]), np.array([2.5]), out_h, out_n)
    assert np.isnan(out_h[0])


def test_array_initial_height_and_bad_shapes(tmp_path):
    spec = GridSpec(0.0, 0.0, 1.0, 1.0, 0.1)
    arr = np.arange(spec.nx * spec.ny, dtype=float).reshape(spec.nx, spec.ny) * 1e-3
    np.save(tmp_path / "h.npy", arr)
    ter = TerrainGrid(spec, None, deformable=False, initial_height=tmp_path / "h.npy")
    assert ter.height(np.array([0.3]), np.array([0.5]))[0] == pytest.approx(arr[3, 5])
    with pytest.raises(InputError, match="wrong shape"):
        TerrainGrid(spec, None, deformable=False, initial_height=np.zeros((3, 3)))
    with pytest.raises(InputError, match="needs a soil"):
        TerrainGrid(spec, None, deformable=True)
    with pytest.raises(InputError, match="spacing_m"):
        GridSpec(0.0, 0.0, 1.0, 1.0, -0.1)


def test_save_and_load_state_roundtrip(tmp_path):
    spec = GridSpec(-0.5, -0.5, 1.0, 1.0, 0.01)
    soil = load_soil("loose_sand_t10")
    ter = TerrainGrid(spec, soil)
    ter.ensure_region(-0.15, 0.15, -0.15, 0.15)
    arr = ter.arrays()
    load_flat_punch(arr, ter.soil_vector, 0.0, 0.0, 0, 0.1, 0.1, 0.0, -0.04, 0.0, 0.1, 0.1, 0.2)
    load_flat_punch(arr, ter.soil_vector, 0.0, 0.0, 0, 0.1, 0.1, 0.0, 0.05, 0.0, 0.1, 0.1, 0.2)
    ter.save_state(tmp_path / "t.npz")
    other = TerrainGrid(spec, soil)
    other.load_state(tmp_path / "t.npz")
    for f in ("h", "zu", "pu"):
        xs, ys, a = ter.sample(f, -0.2, 0.2, -0.2, 0.2)
        _, _, b = other.sample(f, -0.2, 0.2, -0.2, 0.2)
        np.testing.assert_array_equal(a, b)
    xs, ys, rut = other.sinkage_map(-0.2, 0.2, -0.2, 0.2)
    assert rut.max() > 0.005  # a plastic rut remains under the plate after it lifted off
    bad = TerrainGrid(GridSpec(-0.5, -0.5, 1.0, 1.0, 0.02), soil)
    with pytest.raises(InputError, match="geometry differs"):
        bad.load_state(tmp_path / "t.npz")


def test_hfield_mirror_normalises_and_orients_rows():
    import mujoco

    from hsstm_mj.terrain.hfield import HFieldMirror

    xml = """<mujoco><asset><hfield name="hf" nrow="11" ncol="21" size="1 0.5 0.4 0.05"/></asset>
    <worldbody><geom name="g" type="hfield" hfield="hf" pos="0 0 -0.2"/></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    spec = GridSpec(-2.0, -2.0, 4.0, 4.0, 0.02)
    ter = TerrainGrid(spec, None, deformable=False, initial_height=lambda x, y: 0.1 * y)
    mirror = HFieldMirror(model, ter, "hf", "g")
    assert mirror.sync()
    data = model.hfield_data.reshape(11, 21)
    # height = geom_z + data * size_z  ->  data = (0.1 y + 0.2) / 0.4; row 0 is y = -0.5
    np.testing.assert_allclose(data[0], (0.1 * -0.5 + 0.2) / 0.4, atol=1e-6)
    np.testing.assert_allclose(data[-1], (0.1 * 0.5 + 0.2) / 0.4, atol=1e-6)
    assert not mirror.sync()  # unchanged terrain: no copy


def test_apply_pressure_field_follows_the_law_and_keeps_the_rut():
    """Reference: Bekker's closed-form inverse z = (p / (k_c/b + k_phi))^(1/n) on virgin soil, the
    unloading line for the rut (z_u - p_u/k_u) and the elastic reload to the same depth (SPEC (157))."""
    from hsstm_mj.soil import laws_numba as laws

    soil = load_soil("loose_sand_t10")
    vec = soil.packed()
    ter = TerrainGrid(GridSpec(-0.5, -0.5, 1.0, 1.0, 0.01), soil)
    xs, ys = np.meshgrid(np.arange(-0.05, 0.051, 0.01), np.arange(-0.05, 0.051, 0.01))
    x, y = xs.ravel(), ys.ravel()
    p = 80e3
    b = 0.1
    ter.apply_pressure(x, y, p, b)
    z_closed = (p / (vec[3] / b + vec[4])) ** (1 / vec[2])
    np.testing.assert_allclose(-ter.height(x, y), z_closed, rtol=1e-9)
    ter.apply_pressure(x, y, 0.0, b)
    rut = laws.plastic_sinkage(vec, z_closed, p)
    assert rut > 0.005
    np.testing.assert_allclose(-ter.height(x, y), rut, rtol=1e-9)
    ter.apply_pressure(x, y, p, b)  # reload: back to the same depth on the elastic line
    np.testing.assert_allclose(-ter.height(x, y), z_closed, rtol=1e-9)
    rigid = TerrainGrid(GridSpec(-0.5, -0.5, 1.0, 1.0, 0.01), None, deformable=False)
    with pytest.raises(InputError, match="rigid ground"):
        rigid.apply_pressure(x, y, p, b)
