"""A synthetic lidar over a synthetic road (README "Sensors"): a 2-D height field of an ISO 8608
class with a sine patch, scanned from a vehicle driving over it by a spinning lidar of rings ×
azimuths, with range noise, lost echoes, occlusion and returns lost at grazing incidence; and the
ranger under the wheel on the same field, so that a preview can be checked against the
drive-over.

``python bags/make_samples.py lidar_classC_5mps`` writes the sample bag from its seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..model.iso8608 import go_of_class
from ..model.profile import random_profile
from ..model.traction import OperatingPoint
from ..model.tyre import Tyre
from .io import INPUT_TYPES, BagWriter
from .samples import NOISE, RANGE_LIMITS, RATES, SENSOR_HEIGHT, Stamper, _ticks

# A 32-ring lidar tilted at the road, as a vehicle's road-preview lidar is: 20 rings between −9°
# and −2° (the ground from 11 to 50 m at 1.8 m), 12 others up to +10°.
RINGS = tuple(float(e) for e in np.concatenate([np.linspace(-25.0, -10.0, 4), np.linspace(-9.0, -2.0, 20),
                                                np.linspace(-1.0, 10.0, 8)]))


@dataclass(frozen=True)
class Lidar:
    """A spinning lidar: ring elevations [deg], ``azimuths`` per turn, level at ``position`` [m]
    on the base (its extrinsics' translation, no rotation), range ``noise`` [m] along the beam."""

    rings: tuple[float, ...] = RINGS
    azimuths: int = 1024
    position: tuple[float, float, float] = (1.0, 0.0, 1.8)
    max_range: float = 80.0
    noise: float = 0.01
    dropout: float = 0.02  # echoes lost at random
    grazing: float = 1.5  # deg: a beam meeting the ground flatter than this returns nothing
    rate: float = 10.0  # Hz

    def directions(self) -> np.ndarray:
        """Unit beam directions in the sensor frame, ring-major (rings × azimuths, 3)."""
        elev = np.radians(np.asarray(self.rings))[:, None]
        az = (2.0 * np.pi * np.arange(self.azimuths) / self.azimuths)[None, :]
        out: np.ndarray = np.stack([np.cos(elev) * np.cos(az), np.cos(elev) * np.sin(az), np.sin(elev) * np.ones_like(az)], axis=-1)
        return out


@dataclass(frozen=True)
class Scene:
    """Heights [m] on a grid: ``x0 + i·dx`` along, ``−width/2 + j·dy`` across."""

    heights: np.ndarray  # (along, across)
    dx: float
    dy: float
    x0: float
    width: float

    def at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear heights at (x, y) [m] (the edge rows beyond the grid)."""
        fi = np.clip((x - self.x0) / self.dx, 0.0, self.heights.shape[0] - 1.001)
        fj = np.clip((y + self.width / 2.0) / self.dy, 0.0, self.heights.shape[1] - 1.001)
        i, j = fi.astype(np.int64), fj.astype(np.int64)
        a, b = fi - i, fj - j
        h = self.heights
        return (h[i, j] * (1 - a) * (1 - b) + h[i + 1, j] * a * (1 - b) + h[i, j + 1] * (1 - a) * b
                + h[i + 1, j + 1] * a * b)


SINE_PATCH = (0.008, 1.5, 60.0, 100.0)  # amplitude [m], wavelength [m], from x, to x [m]


def make_scene(road_class: str, length: float, seed: int, dx: float = 0.005, width: float = 6.0, x0: float = -10.0,
               sine: tuple[float, float, float, float] = SINE_PATCH) -> Scene:
    """A height field of ISO class ``road_class`` (n = 2): independent profiles every metre across,
    blended linearly between, plus a sine patch (amplitude, wavelength, from, to) tapered at its ends."""
    lanes = int(width) + 1
    go = go_of_class(road_class)
    count = int(round(length / dx))
    rows = np.stack([random_profile(length, dx, go, 2.0, seed=seed * 100 + k, band=(0.02, 0.5 / dx))[:count]
                     for k in range(lanes)], axis=1)
    across = np.linspace(0.0, lanes - 1.0, int(round(width / 0.1)) + 1)
    k = np.minimum(across.astype(np.int64), lanes - 2)
    w = across - k
    heights = rows[:, k] * (1 - w) + rows[:, k + 1] * w
    x = x0 + np.arange(count) * dx
    amp, wavelength, start, end = sine
    taper = np.clip(np.minimum(x - start, end - x) / wavelength, 0.0, 1.0)
    heights += (amp * np.sin(2 * np.pi * (x - start) / wavelength) * np.sin(0.5 * np.pi * taper) ** 2)[:, None]
    return Scene(heights, dx, 0.1, x0, width)


def scan(scene: Scene, lidar: Lidar, base: tuple[float, float], rng: np.random.Generator) -> np.ndarray:
    """One turn of ``lidar`` from a level base at (x, y) [m] on ``scene``: (rings × azimuths, 3)
    float32 points [m] in the sensor frame, NaN where a beam returns nothing (up, too far, too
    grazing, occluded or lost)."""
    d = lidar.directions().reshape(-1, 3)
    origin = np.array([base[0] + lidar.position[0], base[1] + lidar.position[1], lidar.position[2]])
    down = np.flatnonzero(d[:, 2] < -1e-6)
    dz = d[down, 2]
    reach = origin[2] / -dz  # on flat ground
    moved = np.zeros_like(reach)
    for _ in range(12):  # where the beam's height is the field's: a fixed point from the flat ground
        height = scene.at(origin[0] + reach * d[down, 0], origin[1] + reach * d[down, 1])
        nxt = (origin[2] - height) / -dz
        moved, reach = np.abs(nxt - reach), nxt
    t = np.full(d.shape[0], np.nan)
    converged = moved < 1e-4  # a beam that does not settle meets a face the field hides from it: occluded
    t[down[converged]] = reach[converged]
    grazing = np.degrees(np.arcsin(np.clip(-d[:, 2], 0.0, 1.0)))
    t[(grazing < lidar.grazing) | (t > lidar.max_range) | (rng.random(t.size) < lidar.dropout)] = np.nan
    t = t + rng.normal(0.0, lidar.noise, t.size)
    points: np.ndarray = (d * t[:, None]).astype(np.float32)
    return points


@dataclass(frozen=True)
class LidarRun:
    """A drive over a scene: the lidar's clouds, the ranger under the wheel, odometry, joints."""

    name: str
    road_class: str
    speed: float  # m/s
    duration: float  # s
    seed: int
    pressure: float = 137.9e3
    slip: float = 0.2
    lidar: Lidar = field(default_factory=Lidar)


LIDAR_RUN = LidarRun("lidar_classC_5mps", "C", 5.0, 8.0, seed=41)
POINT_FIELDS = (("x", 0), ("y", 4), ("z", 8))  # FLOAT32 each, 12 bytes a point


def cloud_message(stamper: Stamper, t: float, points: np.ndarray, rings: int) -> tuple[int, Any]:
    """(time [ns], sensor_msgs/PointCloud2) of an ordered cloud of ``rings`` rows."""
    h, ns = stamper.header(t, "lidar_link")
    fields = [stamper.make("sensor_msgs/msg/PointField", name=n, offset=o, datatype=7, count=1) for n, o in POINT_FIELDS]
    width = points.shape[0] // rings
    msg = stamper.make(INPUT_TYPES["points"], header=h, height=rings, width=width, fields=fields, is_bigendian=False,
                       point_step=12, row_step=12 * width, data=np.frombuffer(points.tobytes(), dtype=np.uint8),
                       is_dense=False)
    return ns, msg


def write_lidar_run(run: LidarRun, directory: Path, overwrite: bool = True) -> Path:
    """Simulate ``run`` on its scene and write it as a bag in ``directory``; returns its path."""
    rng = np.random.default_rng(run.seed)
    lidar = run.lidar
    scene = make_scene(run.road_class, run.speed * run.duration + lidar.max_range + 30.0, run.seed)
    out = BagWriter(directory / run.name, "mcap", overwrite=overwrite, compress=True, command="sample")
    stamper = Stamper(out.store)
    messages: list[tuple[int, int, str, Any]] = []
    for t in _ticks(0.0, run.duration, lidar.rate):
        ns, msg = cloud_message(stamper, t, scan(scene, lidar, (run.speed * t, 0.0), rng), len(lidar.rings))
        messages.append((ns, 3, "points", msg))
    for t in _ticks(0.0, run.duration, RATES["range"]):
        ground = float(scene.at(np.array([run.speed * t]), np.array([0.0]))[0])
        h, ns = stamper.header(t, "range_link")
        messages.append((ns, 2, "range", stamper.make(INPUT_TYPES["range"], header=h, radiation_type=0, field_of_view=0.1,
                                                      min_range=RANGE_LIMITS[0], max_range=RANGE_LIMITS[1],
                                                      range=SENSOR_HEIGHT - ground + float(rng.normal(0.0, NOISE["range"])),
                                                      variance=NOISE["range"] ** 2)))
    state = Tyre().at(run.pressure)
    omega = float(run.speed / (state.rolling_radius * (1.0 - run.slip)))
    torque = float(OperatingPoint(run.pressure, run.speed, run.slip).drive_torque())
    for t in _ticks(0.0, run.duration, RATES["odom"]):
        ns, odom = stamper.odom(t, run.speed, rng)
        messages.append((ns, 0, "odom", odom))
    for t in _ticks(0.0, run.duration, RATES["joint_states"]):
        h, ns = stamper.header(t, "")
        messages.append((ns, 0, "joint_states", stamper.make(INPUT_TYPES["joint_states"], header=h, name=["wheel"],
                                                             position=np.array([omega * t]), velocity=np.array([omega]),
                                                             effort=np.array([torque]))))
    messages.sort(key=lambda m: (m[0], m[1], m[2]))
    with out:
        for ns, _, topic, msg in messages:
            out.write(f"/{topic}", INPUT_TYPES[topic], ns, msg)
    return out.path
