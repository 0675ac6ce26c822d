"""HSSTM flexible tire on deformable soil: the ``"soil"`` contact law and :class:`SoilTire`.

The physics is in :func:`hsstm_mj.tire.soil_contact_numba.soil_tip_contact` (docs/hsstm_soil.md):
the tread tips load the terrain grid through their footprints, with the multi-pass pressure law,
soil damping, Janosi / muskeg / snow shear from each tip's own shear displacement, and bulldozing.
This module packs the law's parameter vector, registers the law as ``"soil"`` and provides:

- :func:`pack_soil`: ``lpar`` from a :class:`~hsstm_mj.tire.params.TireParams` (and a soil);
- :func:`prepare_lpar`: the per-step hook that binds the terrain's soil vector and the rim velocity
  into ``lpar`` (the law's signature carries neither);
- :class:`SoilTire`: :class:`~hsstm_mj.tire.model.HsstmTire` with that hook called every step and the
  soil channels (sinkage, patch, bulldozing, ``b``) in its output.

``b`` of the pressure law (SPEC section 1, Decision): the lateral width of the patch of the
previous substep, over the footprints of the tips in contact (the tread width before the first
contact), as for the rigid wheel; the loading radius ``sqrt(A/pi)`` and hydraulic diameter ``4A/L``
come from the same patch's bounding rectangle.
"""
from __future__ import annotations

import math

import numpy as np

from hsstm_mj.coupling.interface import WheelState
from hsstm_mj.errors import InputError, SimulationBlowUp
from hsstm_mj.soil.layout import N_PARAMS
from hsstm_mj.tire import soil_contact_numba as sc
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.contact_numba import register_contact_law
from hsstm_mj.tire.model import HsstmTire
from hsstm_mj.tire.params import TireParams, load_tire

#: Bound of the soil's tangent stiffness per unit area used for the substep choice [Pa/m]:
#: the stiffest shipped unloading line, ``k_0 + A_u z_u`` of the Table 10 soft soil at 0.3 m of
#: rut (``503 MPa/m^2 x 0.3 m``, about 1.5e8), rounded up. For the LTX the tread's share of the
#: per-mass bound is then 13 %, the structure's elements the rest.
SOIL_STIFFNESS_BOUND = 2.0e8


def pack_soil(params: TireParams, soil=None, *, bulldozing: bool = True, v_bulldozing: float = 0.05,
              contact_gap_m: float = 2.0e-3) -> np.ndarray:
    """Parameter vector of the soil contact law for tire ``params`` (see :func:`pack_footprint`).

    The tread footprint of a tip is ``L_t = 2 pi r_b / (N_seg n_circ)`` by ``L_l = w / (N_elm n_lat)``
    (their product is the structure's tip area ``T_AREA``).
    """
    return pack_footprint(2.0 * math.pi * params.belt_radius / params.n_seg / params.n_tread_circ,
                          params.belt_width / params.n_elm / params.n_tread_lat, params.belt_width,
                          n_elm=params.n_elm, n_tip=params.n_tread_circ * params.n_tread_lat,
                          n_lat=params.n_tread_lat, soil=soil, bulldozing=bulldozing,
                          v_bulldozing=v_bulldozing, contact_gap_m=contact_gap_m)


def pack_footprint(length_m: float, width_m: float, tread_width_m: float, *, n_elm: int, n_tip: int,
                   n_lat: int, soil=None, bulldozing: bool = True, v_bulldozing: float = 0.05,
                   contact_gap_m: float = 2.0e-3) -> np.ndarray:
    """Parameter vector of the soil contact law (layout ``P_*`` of :mod:`soil_contact_numba`).

    Parameters
    ----------
    length_m, width_m : float
        Tread footprint of one tip along its circumferential direction ``e_t`` and along ``e_y`` [m].
    tread_width_m : float
        Tread width: ``b`` of the pressure law before the first contact [m].
    n_elm, n_tip, n_lat : int
        Masses across a segment, tips per mass, tips across a mass (to find the tread-edge tips
        that take the lateral bulldozing force).
    soil : SoilParams or ndarray, optional
        Soil (or its packed vector); normally bound from the terrain by :func:`prepare_lpar`.
    bulldozing : bool
        Include the bulldozing resistance (SPEC (11), (25)-(26)).
    v_bulldozing : float
        Rim speed below which bulldozing is scaled down linearly to zero [m/s] (as the rigid wheel).
    contact_gap_m : float
        A tip is in contact (accumulates shear displacement) while its gap to the current soil
        surface is below this [m]; the surface under a loaded patch is the tire's own surface, so
        this only has to exceed the interpolation error of a curved tread on the grid (a fraction
        of a millimetre for 4 cm cells).
    """
    for key, v in (("length_m", length_m), ("width_m", width_m), ("tread_width_m", tread_width_m),
                   ("v_bulldozing", v_bulldozing)):
        if not (v > 0.0 and math.isfinite(v)):
            raise InputError("must be positive", key=key, value=v, allowed="> 0")
    if not (contact_gap_m >= 0.0 and math.isfinite(contact_gap_m)):
        raise InputError("must be >= 0", key="contact_gap_m", value=contact_gap_m, allowed=">= 0 m")
    lp = np.zeros(sc.N_LPAR)
    lp[sc.P_LT] = length_m
    lp[sc.P_LL] = width_m
    w = tread_width_m
    lp[sc.P_NE] = n_elm
    lp[sc.P_NTIP] = n_tip
    lp[sc.P_NLAT] = n_lat
    lp[sc.P_BULLDOZE] = 1.0 if bulldozing else 0.0
    lp[sc.P_V_BULL] = v_bulldozing
    lp[sc.P_GAP_CONTACT] = contact_gap_m
    length = 0.5 * w                      # patch before the first contact, as the rigid wheel
    area = w * length
    lp[sc.P_B] = w
    lp[sc.P_REQ] = math.sqrt(area / math.pi)
    lp[sc.P_DH] = 4.0 * area / (2.0 * (w + length))
    lp[sc.P_BOX:sc.P_BOX + 4] = -1.0
    lp[sc.P_MEMO_N] = np.nan              # empty z_u ** n memo
    if soil is not None:
        vec = soil.packed() if hasattr(soil, "packed") else np.asarray(soil, dtype=float)
        if vec.shape != (N_PARAMS,):
            raise InputError("soil vector has the wrong length", key="soil", value=vec.shape,
                             allowed=f"({N_PARAMS},)")
        lp[sc.P_SOIL:sc.P_SOIL + N_PARAMS] = vec
        lp[sc.P_HAVE_SOIL] = 1.0
    return lp


def prepare_lpar(lpar: np.ndarray, wheel: WheelState, terrain) -> None:
    """Per-step hook: bind the terrain's soil and this step's rim velocity into ``lpar`` (in place).

    Raises InputError for a terrain the law cannot load (not a deformable terrain grid).
    """
    vec = getattr(terrain, "soil_vector", None)
    if vec is None or not getattr(terrain, "deformable", False):
        raise InputError("the soil contact law needs a deformable TerrainGrid (rigid ground: use a "
                         "rigid contact law such as 'rigid_bristle_coulomb')", source="terrain",
                         key="deformable", value=getattr(terrain, "deformable", type(terrain).__name__))
    blk = lpar[sc.P_SOIL:sc.P_SOIL + N_PARAMS]
    if lpar[sc.P_HAVE_SOIL] == 0.0 or not np.array_equal(blk, vec):
        blk[:] = vec
        lpar[sc.P_HAVE_SOIL] = 1.0
    lpar[sc.P_VC:sc.P_VC + 3] = wheel.velocity
    lpar[sc.P_HAVE_RIM] = 1.0


def _pack_registered(params: TireParams) -> np.ndarray:
    raise InputError("the 'soil' contact law needs the terrain's soil and the rim velocity every "
                     "step: use hsstm_mj.tire.soil_contact.SoilTire(params) (or pass "
                     "lpar=pack_soil(params, soil) and call prepare_lpar(tire.lpar, wheel, terrain) "
                     "before each step)", key="contact.law", value="soil",
                     allowed="SoilTire(params)")


def _max_stiffness(params: TireParams, tip_area: float) -> float:
    return SOIL_STIFFNESS_BOUND * tip_area


SOIL_LAW = register_contact_law("soil", sc.soil_tip_contact, sc.N_STATE, _pack_registered,
                                _max_stiffness, implicit_damping=True)


class SoilTire(HsstmTire):
    """HSSTM flexible tire on a deformable :class:`~hsstm_mj.terrain.grid.TerrainGrid`.

    Parameters
    ----------
    params : TireParams or str
        Tire parameters or the name / path of a tire file.
    bulldozing : bool
        Include the bulldozing resistance.

    The output adds ``sinkage_m`` (largest sinkage of a loaded node below its initial surface) and
    the channels ``bulldozing_force``, ``bulldozing_depth``, ``patch_width``, ``patch_length``,
    ``contact_nodes``, ``law_b``, ``sinkage``, ``Fz_grid`` (sum of node pressure x covered cell
    area: the vertical force the grid carries in normal stress) and ``pressure_max`` (largest normal
    stress on a tip in contact at the last substep [Pa]). Its W-axis is taken on the level ground
    (normal = world z, as for the rigid wheel on soil), not on the mean normal of the loaded tips. ``get_state`` / ``set_state`` add
    the law's memory (``lpar``) to the structure's state; the terrain keeps its own
    (:meth:`~hsstm_mj.terrain.grid.TerrainGrid.save_state`).
    """

    #: as the rigid wheel on soil: W-axis and loaded radius on the level ground the grid starts
    #: from. The force-weighted normal of the loaded tips leans with the front of a deep rut (10 deg
    #: on soft LETE sand at 60 mm of sinkage), which would tilt x_W into the load.
    _level_ground_frame = True

    def __init__(self, params: TireParams | str, *, bulldozing: bool = True):
        p = params if isinstance(params, TireParams) else load_tire(params)
        super().__init__(p, contact_law=SOIL_LAW, lpar=pack_soil(p, bulldozing=bulldozing))
        #: the terrain whose soil ``lpar`` holds (its soil vector is fixed at construction): the
        #: steps that follow only bind the rim velocity
        self._bound_terrain = None

    def check_terrain(self, terrain) -> None:
        if getattr(terrain, "soil_vector", None) is None or not getattr(terrain, "deformable", False):
            raise InputError("SoilTire needs a deformable TerrainGrid", source="terrain",
                             key="deformable", value=getattr(terrain, "deformable", None))
        if terrain.spec.length_y_m < self.params.belt_width:
            raise InputError("tire wider than the terrain strip", source="terrain", key="length_y_m",
                             value=terrain.spec.length_y_m,
                             allowed=f">= belt width {self.params.belt_width} m")

    def reset(self, wheel: WheelState, terrain=None) -> None:
        self.check_terrain(terrain)
        prepare_lpar(self.lpar, wheel, terrain)
        self._bound_terrain = terrain
        super().reset(wheel, terrain)

    def advance(self, wheel: WheelState, terrain, dt: float) -> np.ndarray:
        if terrain is self._bound_terrain:
            lp = self.lpar
            lp[sc.P_VC], lp[sc.P_VC + 1], lp[sc.P_VC + 2] = wheel.velocity.tolist()
        else:
            prepare_lpar(self.lpar, wheel, terrain)
            self._bound_terrain = terrain
        s = super().advance(wheel, terrain, dt)
        if self.lpar[sc.D_STATUS] != 0.0:
            raise self.status_error(wheel.position)
        terrain.version += 1          # the law wrote the node states (hfield mirrors re-sync)
        return s

    def status_error(self, position) -> SimulationBlowUp:
        """The error of a step whose soil law flagged a footprint off the allocated terrain."""
        return SimulationBlowUp(f"HSSTM tire '{self.params.name}' at t = {self.time:.6g} s: a "
                                f"tread footprint reached unallocated terrain (wheel at "
                                f"{np.round(position, 3).tolist()})")

    def _channels(self, s: np.ndarray) -> tuple[float, dict]:
        _, extra = super()._channels(s)
        extra.update(self.patch())
        extra["pressure_max"] = float(s[sk.S_PMAX])
        return extra["sinkage"], extra

    def patch(self) -> dict[str, float]:
        """Soil channels of the last committed substep (see the class docstring)."""
        lp = self.lpar
        return {"bulldozing_force": float(lp[sc.D_BULL]), "bulldozing_depth": float(lp[sc.D_DEPTH]),
                "patch_width": float(lp[sc.D_WIDTH]), "patch_length": float(lp[sc.D_LENGTH]),
                "contact_nodes": float(lp[sc.D_NODES]), "law_b": float(lp[sc.P_B]),
                "Fz_grid": float(lp[sc.D_FZ_GRID]), "sinkage": float(lp[sc.D_SINK])}

    def get_state(self) -> dict[str, np.ndarray]:
        st = super().get_state()
        st["soil_lpar"] = self.lpar.copy()
        return st

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        super().set_state(state)
        if "soil_lpar" in state:
            lp = np.asarray(state["soil_lpar"], dtype=float)
            if lp.shape != self.lpar.shape:
                raise InputError("soil law state has the wrong shape", key="soil_lpar",
                                 value=lp.shape, allowed=str(self.lpar.shape))
            self.lpar[:] = lp
            self._bound_terrain = None           # re-check the soil against the next terrain
