"""The tire interface shared by every tire model (rigid wheel, HSSTM flexible tire, Magic Formula).

A tire model receives the wheel's kinematics (:class:`WheelState`) once per MuJoCo step, between
``mj_step1`` and ``mj_step2``, together with the terrain it rolls on, and returns a
:class:`TireOutput`. The coupling layer (:mod:`hsstm_mj.coupling.hook`) writes the returned wrench into
``xfrc_applied``. Tire models never touch MuJoCo themselves.

Frames (SPEC section 0, TYDEX/STI):

- world: ISO 8855, x forward, y left, z up.
- wheel body frame: the MJCF wheel body's frame; its local **y axis is the spin axis** and its origin
  is the wheel centre.
- C-axis (at the wheel centre): ``x_C`` in the wheel plane parallel to the local ground plane,
  ``y_C`` = spin axis, ``z_C = x_C x y_C`` (in the wheel plane, up).
- W-axis (at the contact-patch centre): ``x_W = x_C``, ``z_W`` = ground normal, ``y_W = z_W x x_W``.

Slip (SPEC section 0):

- ``slip_ratio`` (vehicle dynamics, (199)): ``kappa = (R_e Omega - V_x) / max(|V_x|, v_eps)``,
  positive = driving.
- ``slip_terra`` (terramechanics): ``i = (R Omega - V_x) / max(|R Omega|, |V_x|, v_eps)``: the classic
  ``1 - V/(R Omega)`` when driving and ``R Omega / V - 1`` when braking, bounded to [-1, 1].
- ``slip_angle`` (ISO / TYDEX W-axis, as MF-Tyre and MFeval): ``alpha = atan2(V_cy, |V_cx|)`` from
  the wheel-centre velocity in the C-axis: positive when the wheel moves towards its own left (+y)
  of its heading. A tyre with the usual negative cornering stiffness (``PKY1 < 0``) then produces a
  **negative** F_y and a positive (aligning) M_z at positive slip angle. In the single-wheel rig a
  positive toe angle (wheel heading rotated left of the direction of travel) is a negative slip
  angle and gives a positive F_y.
- ``camber``: ``gamma = asin(n . y_C)`` with ``n`` the ground normal: a positive camber is a
  right-hand rotation of the wheel about ``x_C`` (ISO), i.e. the wheel top leans towards ``-y_C``.
"""
from __future__ import annotations

import abc
import dataclasses
from dataclasses import dataclass

import numpy as np

from hsstm_mj.coupling import frames_numba as fk

#: speed below which slip denominators are regularised [m/s]
SLIP_SPEED_EPS = 0.05


def cross3(a, b) -> np.ndarray:
    """Cross product of two 3-vectors on Python floats (``np.cross`` costs 20-90 us per call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@dataclass
class WheelState:
    """Kinematics of one wheel body, fresh after ``mj_step1``.

    Attributes
    ----------
    position : (3,) wheel centre in world [m]
    rotation : (3, 3) world-from-wheel-body rotation; column 1 is the spin axis
    velocity : (3,) linear velocity of the wheel centre in world [m/s]
    angular_velocity : (3,) angular velocity of the wheel body in world [rad/s]
    time : simulation time [s]
    """

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    time: float = 0.0

    @property
    def spin_axis(self) -> np.ndarray:
        return self.rotation[:, 1]

    @property
    def spin_rate(self) -> float:
        """Angular speed about the spin axis, Omega [rad/s] (positive = rolling forward for y left)."""
        return float(self.angular_velocity @ self.rotation[:, 1])


def c_and_w_axes(spin_axis: np.ndarray, ground_normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the C-axis and W-axis rotation matrices (columns = axes in world).

    ``x_C = normalise(y_C x n)``: for an upright wheel (``y_C = +y``, ``n = +z``) that is ``+x``.
    """
    y_c = spin_axis / np.linalg.norm(spin_axis)
    n = ground_normal / np.linalg.norm(ground_normal)
    x_c = np.cross(y_c, n)
    norm = np.linalg.norm(x_c)
    if norm < 1e-9:  # wheel lying flat: any heading will do, pick world x projected
        x_c = np.array([1.0, 0.0, 0.0]) - n * n[0]
        norm = np.linalg.norm(x_c)
    x_c /= norm
    z_c = np.cross(x_c, y_c)
    y_w = np.cross(n, x_c)
    c_axes = np.column_stack((x_c, y_c, z_c))
    w_axes = np.column_stack((x_c, y_w, n))
    return c_axes, w_axes


def slip_quantities(v_centre_world: np.ndarray, spin_rate: float, effective_radius_m: float,
                    c_axes: np.ndarray, ground_normal: np.ndarray) -> dict[str, float]:
    """Slip ratio (both definitions), slip angle and camber, SPEC section 0 / (199)."""
    v_c = c_axes.T @ v_centre_world
    vx, vy = float(v_c[0]), float(v_c[1])
    r_omega = effective_radius_m * spin_rate
    kappa = (r_omega - vx) / max(abs(vx), SLIP_SPEED_EPS)
    i_terra = (r_omega - vx) / max(abs(r_omega), abs(vx), SLIP_SPEED_EPS)
    alpha = float(np.arctan2(vy, abs(vx)))
    camber = float(np.arcsin(np.clip(ground_normal @ c_axes[:, 1] / np.linalg.norm(ground_normal),
                                     -1.0, 1.0)))
    return {"slip_ratio": kappa, "slip_terra": i_terra, "slip_angle_rad": alpha, "camber_rad": camber,
            "v_x": vx, "v_y": vy}


@dataclass
class ContactField:
    """Discrete contact pressure / shear field of one tire at one instant.

    Attributes
    ----------
    points : (N, 3) world positions of the contact points (or loaded terrain nodes) [m]
    area : (N,) area carried by each point [m^2]
    pressure : (N,) normal stress [Pa]
    shear : (N, 2) shear stress in the W-axis x/y directions [Pa]
    sinkage : (N,) sinkage below the initial surface [m]
    """

    points: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    area: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    pressure: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    shear: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    sinkage: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))


@dataclass
class TireOutput:
    """Everything a tire model reports for one step (SI units).

    The wrench ``force_world`` / ``moment_world`` acts on the wheel body at the **wheel centre**
    (moment about the centre, world frame); the coupling transports it to the body COM.
    """

    force_world: np.ndarray
    moment_world: np.ndarray
    force_c: np.ndarray            # wheel-centre force in the C-axis [N]
    moment_c: np.ndarray           # wheel-centre moment in the C-axis [N m]
    force_w: np.ndarray            # contact-patch-centre force in the W-axis [N]
    moment_w: np.ndarray           # contact-patch-centre moment in the W-axis [N m]
    contact_centre: np.ndarray     # (3,) world [m]
    ground_normal: np.ndarray      # (3,) world unit vector
    sinkage_m: float               # maximum sinkage below the initial terrain surface [m]
    patch_area_m2: float           # loaded area [m^2]
    slip_ratio: float              # vehicle-dynamics kappa (199) [-]
    slip_terra: float              # terramechanics slip i [-]
    slip_angle_rad: float
    camber_rad: float
    in_contact: bool
    contact_field: ContactField | None = None
    extra: dict[str, float] = dataclasses.field(default_factory=dict)

    def scalars(self) -> dict[str, float]:
        """Flat scalar channels for logging (names are stable; see docs/coupling.md)."""
        out = {
            "Fx": self.force_w[0], "Fy": self.force_w[1], "Fz": self.force_w[2],
            "Mx": self.moment_w[0], "My": self.moment_w[1], "Mz": self.moment_w[2],
            "Fx_c": self.force_c[0], "Fy_c": self.force_c[1], "Fz_c": self.force_c[2],
            "Mx_c": self.moment_c[0], "My_c": self.moment_c[1], "Mz_c": self.moment_c[2],
            "sinkage": self.sinkage_m, "patch_area": self.patch_area_m2,
            "slip_ratio": self.slip_ratio, "slip_terra": self.slip_terra,
            "slip_angle": self.slip_angle_rad, "camber": self.camber_rad,
            "contact_x": self.contact_centre[0], "contact_y": self.contact_centre[1],
            "contact_z": self.contact_centre[2],
        }
        out.update(self.extra)
        return {k: float(v) for k, v in out.items()}


def make_output(force_world, moment_world_centre, contact_centre, ground_normal, wheel: WheelState,
                effective_radius_m: float, sinkage_m: float, patch_area_m2: float,
                contact_field: ContactField | None = None, extra: dict | None = None) -> TireOutput:
    """Build a :class:`TireOutput` from a world wrench at the wheel centre.

    Computes the C-axis and W-axis components (moment at the contact centre
    ``M_W = M_centre + (centre - contact) x F``) and the slip quantities with the fused kernel
    :func:`hsstm_mj.coupling.frames_numba.wheel_output_frames`; :func:`c_and_w_axes` and
    :func:`slip_quantities` are its NumPy reference.
    """
    force_world = np.asarray(force_world, dtype=float)
    moment_world_centre = np.asarray(moment_world_centre, dtype=float)
    contact_centre = np.asarray(contact_centre, dtype=float)
    ground_normal = np.asarray(ground_normal, dtype=float)
    frames = np.empty(fk.N_OUT_WHEEL)
    fk.wheel_output_frames(wheel.rotation, wheel.angular_velocity, ground_normal, force_world,
                           moment_world_centre, wheel.position, contact_centre, wheel.velocity,
                           effective_radius_m, SLIP_SPEED_EPS, frames)
    return output_from_frames(force_world, moment_world_centre, contact_centre, ground_normal,
                              frames, sinkage_m, patch_area_m2, contact_field, extra)


def output_from_frames(force_world: np.ndarray, moment_world_centre: np.ndarray,
                       contact_centre: np.ndarray, ground_normal: np.ndarray, frames: np.ndarray,
                       sinkage_m: float, patch_area_m2: float,
                       contact_field: ContactField | None = None,
                       extra: dict | None = None) -> TireOutput:
    """The :class:`TireOutput` of :func:`make_output` from float arrays and their ``frames``.

    ``frames`` is the output of :func:`hsstm_mj.coupling.frames_numba.wheel_output_frames` for
    this wrench, contact point and normal; the returned wrench components are views into it.
    """
    spin_rate = float(frames[fk.O_SPIN])
    in_contact = bool(patch_area_m2 > 0.0 or force_world.any())
    ex = {"v_x": frames[fk.O_VX], "v_y": frames[fk.O_VY], "omega": spin_rate}
    if extra:
        ex.update(extra)
    # positional, in the order of the fields (keywords cost 1.5 us per call)
    return TireOutput(force_world, moment_world_centre,
                      frames[fk.O_FC:fk.O_FC + 3], frames[fk.O_MC:fk.O_MC + 3],
                      frames[fk.O_FW:fk.O_FW + 3], frames[fk.O_MW:fk.O_MW + 3],
                      contact_centre, ground_normal, float(sinkage_m), float(patch_area_m2),
                      float(frames[fk.O_KAPPA]), float(frames[fk.O_ITERRA]),
                      float(frames[fk.O_ALPHA]), float(frames[fk.O_CAMBER]),
                      in_contact, contact_field, ex)


class TireModel(abc.ABC):
    """A tire model usable by the coupling layer.

    Subclasses hold immutable parameters and explicit state arrays; ``step`` advances the state over
    ``dt`` from the given wheel kinematics and returns the wrench and channels.
    """

    #: effective rolling radius used for slip definitions [m]
    effective_radius_m: float

    @abc.abstractmethod
    def step(self, wheel: WheelState, terrain, dt: float) -> TireOutput:
        """Advance one MuJoCo step of length ``dt`` [s] and return the wheel-centre wrench."""

    def check_terrain(self, terrain) -> None:  # noqa: B027 - optional hook
        """Refuse, with an InputError, a terrain this model cannot run on (default: any is fine)."""

    def reset(self, wheel: WheelState, terrain) -> None:  # noqa: B027 - optional hook
        """Initialise state for a wheel at the given pose (default: nothing to initialise)."""

    def get_state(self) -> dict[str, np.ndarray]:
        """Copy of the model's internal state (for warm starts and batch)."""
        return {}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a state returned by :meth:`get_state`."""
        if state:
            raise ValueError(f"{type(self).__name__} has no state, got keys {sorted(state)}")
