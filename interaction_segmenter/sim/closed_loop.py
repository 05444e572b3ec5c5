"""A compliant robot grating a vegetable: the physics of the closed-loop evaluation.

The robot is a point mass (its orientation held) under a Cartesian impedance law of the kind
FZI's compliance controller realises, with what a controller sends: the diagonal stiffness k in
the end-effector frame, the target position x_t (world) and the target wrench w_t (end-effector
frame):

    m xdd = R K R^T (x_t - x) - R D R^T xd + F_c + R w_t,   D = 2 zeta sqrt(k m) per axis,

F_c the contact force on the tool (what its F/T sensor measures). FZI drives
K e + w_sensor + w_target to zero; at rest in contact with e = 0 that is F_c = -w_t, as here.

The tool holds a vegetable of length L along the end effector's z (pointing down): its tip is
x + R e_z L. The grater is a plane (normal n = the grater's z, at o - n L0 with o the tracked
grater frame and L0 the nominal length: a vegetable of length L0 + h touches it with the end
effector at height h in the grater's frame, as in the kinesthetic demonstrations, whose
contact height varies with the tool) that pushes back on a tip below
it as a spring-damper (only pushing), with Coulomb friction smoothed over 5 mm/s. While pressed
the vegetable is grated: the distance slid over the grater at a normal force >= `grate_min_n`
adds to the grated length, and the vegetable shortens by `wear` per newton and metre slid.
Semi-implicit Euler at `rate_hz` (1 kHz by default).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Contact:
    stiffness: float = 5000.0  # N/m, the vegetable on the grater
    damping: float = 30.0  # N s/m
    friction: float = 0.3
    wear: float = 2.5e-3  # m of vegetable per N of normal force and m slid
    grate_min_n: float = 2.0  # below this the grater only rubs


@dataclass
class GratingTask:
    """One task instance (what the closed-loop comparison draws at random)."""

    grater_origin: FloatArray
    grater_quaternion: FloatArray
    bowl_origin: FloatArray
    bowl_quaternion: FloatArray
    vegetable_length: float  # m, tip below the end effector
    surface_below_m: float  # L0: the grating plane lies this far below the grater frame
    start: FloatArray  # the end effector's start position (world)
    ee_quaternion: FloatArray  # the end effector's (held) orientation


@dataclass
class RobotState:
    position: FloatArray
    velocity: FloatArray
    length: float  # the vegetable's, now
    grated: float = 0.0  # m slid over the grater with enough force
    normal_force: float = 0.0
    contact_force: FloatArray = field(default_factory=lambda: np.zeros(3))  # world, on the tool


class ImpedanceRobot:
    def __init__(
        self,
        task: GratingTask,
        contact: Contact | None = None,
        mass_kg: float = 2.0,
        damping_ratio: float = 0.7,
        rate_hz: float = 1000.0,
    ) -> None:
        self.task = task
        self.contact = contact or Contact()
        self.mass = mass_kg
        self.damping_ratio = damping_ratio
        self.dt = 1.0 / rate_hz
        self.rotation = Rotation.from_quat(task.ee_quaternion).as_matrix()
        self.normal = Rotation.from_quat(task.grater_quaternion).apply([0.0, 0.0, 1.0])
        self.state = RobotState(
            np.asarray(task.start, dtype=np.float64).copy(), np.zeros(3), task.vegetable_length
        )

    def contact_force(self, position: FloatArray, velocity: FloatArray) -> tuple[FloatArray, float]:
        c = self.contact
        tip = position + self.rotation[:, 2] * self.state.length
        surface = self.task.grater_origin - self.normal * self.task.surface_below_m
        depth = -float(self.normal @ (tip - surface))
        if depth <= 0.0:
            return np.zeros(3), 0.0
        normal = max(0.0, c.stiffness * depth - c.damping * float(self.normal @ velocity))
        tangential = velocity - self.normal * float(self.normal @ velocity)
        slide = tangential / np.sqrt(float(tangential @ tangential) + 0.005**2)
        return self.normal * normal - c.friction * normal * slide, normal

    def step(self, stiffness: FloatArray, target: FloatArray, wrench: FloatArray) -> RobotState:
        """One period with the setpoint held (stiffness (6,) and wrench (6,) in the end-effector
        frame, target (3,) world position)."""
        s, r = self.state, self.rotation
        k = np.asarray(stiffness[:3], dtype=np.float64)
        spring = r @ (k * (r.T @ (np.asarray(target) - s.position)))
        damper = r @ (2.0 * self.damping_ratio * np.sqrt(k * self.mass) * (r.T @ s.velocity))
        force, normal = self.contact_force(s.position, s.velocity)
        accel = (spring - damper + force + r @ np.asarray(wrench[:3])) / self.mass
        s.velocity = s.velocity + accel * self.dt
        s.position = s.position + s.velocity * self.dt
        force, normal = self.contact_force(s.position, s.velocity)
        if normal >= self.contact.grate_min_n:
            tangential = s.velocity - self.normal * float(self.normal @ s.velocity)
            slid = float(np.linalg.norm(tangential)) * self.dt
            s.grated += slid
            s.length = max(0.0, s.length - self.contact.wear * normal * slid)
        s.normal_force, s.contact_force = normal, force
        return s

    def sensor_wrench(self) -> FloatArray:
        """(6,) the F/T reading in the end-effector frame (the contact force; no torque)."""
        return np.concatenate([self.rotation.T @ self.state.contact_force, np.zeros(3)])


def draw_task(
    rng: np.random.Generator,
    grater: FloatArray,
    bowl: FloatArray,
    nominal_length: float,
    start_above_m: float = 0.20,
    shift_m: float = 0.10,
    yaw_rad: float = 0.4,
    length_spread_m: float = 0.06,
    start_spread_m: float = 0.05,
) -> GratingTask:
    """A task instance: grater and bowl shifted and turned about z, vegetable length and start
    position drawn, as the kinesthetic demonstrations vary (`sim.kinesthetic`)."""
    placements = []
    for centre in (grater, bowl):
        shift = rng.uniform(-0.5, 0.5, 2) * shift_m
        yaw = Rotation.from_euler("z", rng.uniform(-1.0, 1.0) * yaw_rad)
        placements.append((np.asarray(centre) + np.array([shift[0], shift[1], 0.0]), yaw))
    length = nominal_length + rng.uniform(-0.5, 0.5) * length_spread_m
    (g_origin, g_rot), (b_origin, b_rot) = placements
    above = g_origin + g_rot.apply([0.0, 0.0, start_above_m + length - nominal_length])
    start = above + rng.uniform(-1.0, 1.0, 3) * start_spread_m
    down = g_rot * Rotation.from_euler("x", np.pi)  # tool down, turned with the grater
    return GratingTask(
        g_origin,
        g_rot.as_quat(),
        b_origin,
        b_rot.as_quat(),
        length,
        nominal_length,
        start,
        down.as_quat(),
    )
