"""A minimal single-wheel rig driving the tire without MuJoCo (for the analyses and tests).

The wheel centre moves along world x at a prescribed speed, is held laterally (y) and at a fixed
camber; vertically it is either held at a prescribed height or carries a constant load on a body of
mass ``wheel_mass`` (quarter-car without suspension spring); the spin is either prescribed or free
with inertia ``spin_inertia`` and an applied drive torque. The rig integrates its own states with
the semi-implicit Euler rule MuJoCo uses, from the spindle wrench of
:meth:`hsstm_mj.tire.model.HsstmTire.step` (moment about the wheel centre).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hsstm_mj.coupling.interface import TireOutput, WheelState


@dataclass
class RigState:
    x: float
    z: float
    vz: float
    spin_angle: float
    omega: float
    t: float = 0.0


class WheelRig:
    """Prescribed-speed carriage with optional free vertical and free spin DOF.

    Parameters
    ----------
    tire : TireModel
    ground : the terrain / ground shape handed to the tire
    speed : forward speed [m/s]
    load_n : constant vertical load on the wheel [N] (None: height held at ``z0``)
    wheel_mass : mass of the vertically free body (rim + share of the carriage) [kg]
    damping : vertical damper between the free body and the carriage [N s/m]
    spin_inertia : wheel polar inertia [kg m^2] (None: spin prescribed at ``omega0``)
    camber_rad : fixed camber (rotation about x)
    """

    def __init__(self, tire, ground, *, speed: float, z0: float, omega0: float,
                 load_n: float | None = None, wheel_mass: float = 30.0, damping: float = 0.0,
                 spin_inertia: float | None = 1.2, camber_rad: float = 0.0, drive_torque=0.0,
                 gravity: float = 9.81):
        self.tire = tire
        self.ground = ground
        self.speed = float(speed)
        self.load_n = load_n
        self.wheel_mass = float(wheel_mass)
        self.damping = float(damping)
        self.spin_inertia = spin_inertia
        self.camber_rad = float(camber_rad)
        self.R_camber = Rotation.from_rotvec([camber_rad, 0.0, 0.0]).as_matrix()
        self.drive_torque = drive_torque
        self.gravity = gravity
        self.state = RigState(x=0.0, z=float(z0), vz=0.0, spin_angle=0.0, omega=float(omega0))
        self.last: TireOutput | None = None

    def wheel_state(self) -> WheelState:
        s = self.state
        ca, sa = math.cos(s.spin_angle), math.sin(s.spin_angle)
        R = np.array((ca, 0.0, sa, 0.0, 1.0, 0.0, -sa, 0.0, ca)).reshape(3, 3)
        if self.camber_rad != 0.0:
            R = self.R_camber @ R
        ax, ay, az = self.R_camber[:, 1].tolist()
        omega = s.omega
        return WheelState(np.array((s.x, 0.0, s.z)), R, np.array((self.speed, 0.0, s.vz)),
                          np.array((ax * omega, ay * omega, az * omega)), s.t)

    def reset(self):
        self.tire.reset(self.wheel_state(), self.ground)

    def step(self, dt: float) -> TireOutput:
        """One step: tire forces from the current state, then semi-implicit Euler of the rig."""
        s = self.state
        out = self.tire.step(self.wheel_state(), self.ground, dt)
        if self.load_n is not None:
            m = self.wheel_mass
            # semi-implicit in the damper (stable for any damping)
            s.vz = (s.vz + (out.force_world.item(2) - self.load_n - m * self.gravity) / m * dt) \
                / (1.0 + self.damping / m * dt)
        s.z += s.vz * dt
        if self.spin_inertia is not None:
            mx, my, mz = out.moment_world.tolist()
            ax, ay, az = self.R_camber[:, 1].tolist()
            torque = mx * ax + my * ay + mz * az      # the order of ``moment_world @ axis``
            tq = self.drive_torque(s.t) if callable(self.drive_torque) else float(self.drive_torque)
            s.omega += (torque + tq) / self.spin_inertia * dt
        s.spin_angle += s.omega * dt
        s.x += self.speed * dt
        s.t += dt
        self.last = out
        return out


def free_rolling_omega(tire_params, speed: float, deflection: float) -> float:
    """Initial spin for rolling at ``speed`` with a deflection: ``V / (R0 - deflection / 3)``."""
    return speed / (tire_params.unloaded_radius - deflection / 3.0)


def settle_height(tire_params, load_n: float, stiffness_guess: float = 3.0e5) -> float:
    """A first guess of the wheel-centre height for a load: ``R0 - F / k``."""
    return tire_params.unloaded_radius - load_n / stiffness_guess

