"""Sample bags of a ranger and an IMU on a vehicle's sprung body (README "Sensors").

The body is config/vehicle.yaml's front wheel's quarter car (model/quarter_car.py), integrated in
time over an ISO 8608 road (model/quarter_car_sim.py); it also pitches a little. The IMU sits on
the body above the wheel and reads the body's specific force in its own frame (REP 145: +g up at
rest) with a bias and white noise, and its orientation; the ranger hangs at LEVER from it, a
little ahead of the wheel, and looks along the body's −z. So the ranger reads the road plus the
body's bounce and pitch, as on a real vehicle, and only the IMU can take them out.

Every run is reproducible from its seed: ``python bags/make_samples.py`` rewrites them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..model.geometry import STANDARD_GRAVITY
from ..model.iso8608 import go_of_class
from ..model.profile import random_profile
from ..model.quarter_car import QuarterCar
from ..model.quarter_car_sim import SETTLE, drive
from ..model.traction import OperatingPoint
from ..model.tyre import Tyre
from .io import INPUT_TYPES, BagWriter
from .samples import NOISE, RANGE_LIMITS, RATES, SENSOR_HEIGHT, Stamper, _ticks

BODY = QuarterCar(260.0, 40.0, 25000.0, 1800.0)  # config/vehicle.yaml's front wheel: 300 kg on the tyre
LEVER = (0.6, 0.0, -0.2)  # m: the ranger from the IMU (ahead, and below it)
IMU_RATE = 200.0  # Hz
IMU_NOISE = 0.02  # m/s² per sample, each axis (a MEMS IMU's 1.4 mg/√Hz at 200 Hz)
IMU_BIAS = (0.03, -0.02, 0.05)  # m/s²
PITCH = (0.004, 1.1)  # rad, Hz: the body's pitch, which tilts the ranger's beam and swings its lever arm
DT = 1e-3  # s of the body's integration
DX = 0.002  # m of the road's heights


@dataclass(frozen=True)
class BodyRun:
    """One bag: a road class at a constant speed, the ranger and the IMU on the bouncing body."""

    name: str
    road_class: str
    speed: float  # m/s
    duration: float  # s
    seed: int
    pressure: float = 137.9e3  # Pa
    slip: float = 0.2

    @property
    def go(self) -> float:
        """The road's Go [m³] (n = 2): its class's geometric mean."""
        return go_of_class(self.road_class)


# Each covers the filter's settling (0.9 window lengths) plus a 100 m IRI segment and more.
BODY_RUNS = (
    BodyRun("body_classC_5mps", "C", 5.0, 30.0, seed=31),
    BodyRun("body_classC_10mps", "C", 10.0, 16.0, seed=32),
    BodyRun("body_classD_5mps", "D", 5.0, 30.0, seed=33),
    BodyRun("body_classD_10mps", "D", 10.0, 16.0, seed=34),
)


@dataclass(frozen=True)
class BodyTruth:
    """What the sample's road and body really were: the road under the ranger [m on DX], the body's bounce [m]."""

    road: np.ndarray  # heights along the ranger's path from its first reading, every DX
    body: np.ndarray  # z_s at the IMU rate
    dx: float = DX


def _world_to_body(pitch: float, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """R^T v for a pitch about y (the IMU's frame from the world's)."""
    c, s = math.cos(pitch), math.sin(pitch)
    return (c * v[0] - s * v[2], v[1], s * v[0] + c * v[2])


def simulate_body(run: BodyRun) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], body height z_s [m], its acceleration [m/s²], road x [m], road heights [m]) of ``run``;
    t = 0 is the bag's start, the wheel at x = 0 then."""
    state = Tyre(mass=BODY.mass).at(run.pressure)
    lead = 2.0 * SETTLE  # s driven before the bag starts: drive() keeps what follows its first SETTLE
    length = run.speed * (run.duration + lead + 2.0) + 2.0
    heights = random_profile(length, DX, run.go, 2.0, seed=run.seed, band=(0.1 / run.speed, 20.0))
    x = np.arange(heights.size) * DX - run.speed * (lead + 1.0)
    t_all = np.arange(-lead, run.duration + 1.0, DT)
    wheel_road = np.interp(run.speed * t_all, x, heights)
    ride = drive(BODY, float(state.stiffness), float(state.damping), wheel_road, DT)
    return ride.t - lead, ride.body_height, ride.body_acceleration, x, heights


def write_body_run(run: BodyRun, directory: Path, overwrite: bool = True) -> Path:
    """Simulate ``run`` and write it as a bag in ``directory``; returns the bag's path."""
    rng = np.random.default_rng(run.seed)
    t_body, z_body, a_body, x_road, road = simulate_body(run)
    out = BagWriter(directory / run.name, "mcap", overwrite=overwrite, compress=True, command="sample")
    stamper = Stamper(out.store)
    make, header = stamper.make, stamper.header
    messages: list[tuple[int, int, str, Any]] = []

    def pitch(t: float) -> float:
        return PITCH[0] * math.sin(2.0 * math.pi * PITCH[1] * t)

    def vector(v: tuple[float, float, float]) -> Any:
        return make("geometry_msgs/msg/Vector3", x=v[0], y=v[1], z=v[2])

    covariance = np.diag([1e-4, 1e-4, 1e-4]).ravel()
    for t in _ticks(0.0, run.duration, IMU_RATE):
        theta = pitch(t)
        specific = _world_to_body(theta, (0.0, 0.0, float(np.interp(t, t_body, a_body)) + STANDARD_GRAVITY))
        fx, fy, fz = (float(f + b + rng.normal(0.0, IMU_NOISE)) for f, b in zip(specific, IMU_BIAS))
        rate = PITCH[0] * 2.0 * math.pi * PITCH[1] * math.cos(2.0 * math.pi * PITCH[1] * t)
        h, ns = header(t, "imu_link")
        q = make("geometry_msgs/msg/Quaternion", x=0.0, y=math.sin(theta / 2.0), z=0.0, w=math.cos(theta / 2.0))
        messages.append((ns, 1, "imu", make(INPUT_TYPES["imu"], header=h, orientation=q, orientation_covariance=covariance,
                                             angular_velocity=vector((0.0, rate, 0.0)), angular_velocity_covariance=covariance,
                                             linear_acceleration=vector((fx, fy, fz)),
                                             linear_acceleration_covariance=covariance * IMU_NOISE**2 * 1e4)))
    imu_height = SENSOR_HEIGHT - LEVER[2]  # the IMU above the ground at rest
    for t in _ticks(0.0, run.duration, RATES["range"]):
        theta = pitch(t)
        # The ranger's height: the body's at the IMU plus its lever arm, rotated (world z of R·LEVER).
        ranger = imu_height + float(np.interp(t, t_body, z_body)) - math.sin(theta) * LEVER[0] + math.cos(theta) * LEVER[2]
        ground = float(np.interp(run.speed * t + LEVER[0], x_road, road))
        r = (ranger - ground) / math.cos(theta) + rng.normal(0.0, NOISE["range"])
        h, ns = header(t, "range_link")
        messages.append((ns, 2, "range", make(INPUT_TYPES["range"], header=h, radiation_type=0, field_of_view=0.1,
                                               min_range=RANGE_LIMITS[0], max_range=RANGE_LIMITS[1], range=float(r),
                                               variance=NOISE["range"] ** 2)))
    op = OperatingPoint(run.pressure, run.speed, run.slip)
    state = Tyre(mass=BODY.mass).at(run.pressure)
    omega = float(run.speed / (state.rolling_radius * (1.0 - run.slip)))
    torque = float(op.drive_torque())
    for t in _ticks(0.0, run.duration, RATES["odom"]):
        ns, odom = stamper.odom(t, run.speed, rng)
        messages.append((ns, 0, "odom", odom))
    for t in _ticks(0.0, run.duration, RATES["joint_states"]):
        h, ns = header(t, "")
        messages.append((ns, 0, "joint_states", make(INPUT_TYPES["joint_states"], header=h, name=["wheel"],
                                                     position=np.array([omega * t]),
                                                     velocity=np.array([omega * (1.0 + rng.normal(0.0, NOISE["wheel"]))]),
                                                     effort=np.array([torque + rng.normal(0.0, NOISE["effort"])]))))
    for t in _ticks(0.0, run.duration, RATES["tyre_pressure"]):
        h, ns = header(t, "wheel")
        messages.append((ns, 0, "tyre_pressure", make(INPUT_TYPES["tyre_pressure"], header=h,
                                                      fluid_pressure=run.pressure + rng.normal(0.0, NOISE["pressure"]),
                                                      variance=NOISE["pressure"] ** 2)))
    messages.sort(key=lambda m: (m[0], m[1], m[2]))
    with out:
        for ns, _, topic, msg in messages:
            out.write(f"/{topic}", INPUT_TYPES[topic], ns, msg)
    return out.path


def body_truth(run: BodyRun) -> BodyTruth:
    """The road under ``run``'s ranger and the body's bounce, as the bag's simulation made them."""
    t_body, z_body, _, x_road, road = simulate_body(run)
    start = LEVER[0]  # the ranger's footprint at t = 0
    keep = (x_road >= start) & (x_road <= start + run.speed * run.duration)
    imu_t = _ticks(0.0, run.duration, IMU_RATE)
    return BodyTruth(road[keep], np.interp(imu_t, t_body, z_body))
