"""The preview (preview_estimator's logic, and the offline replay's): lidar clouds → the wheel
track's profile from ``preview_near`` to ``preview_far`` metres ahead → its profile PSD
(``roughness/preview_psd``) → a wheel chain under ``preview/`` → the η_n, verdict and advice the
wheel will meet there, stamped with the time and distance at which it will reach the stretch's
end at the current speed. When the wheel has driven it, the ranger's window of the same stretch
(its ``traction/state``) is what happened: each preview is checked against it.

The stretch's heights are the mean of the returns in each ``preview_dx`` bin (model/preview.py),
interpolated across empty bins, and put on the ranger's grid (``grid_dx``), so the same Welch
windows, content band and fit read both; the band's top is held to a quarter of the returns'
own spacing, and the fit carries the PSD beyond it as for a coarse ranger.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.errors import RoughtracError
from ..model.geometry import heading
from ..model.preview import LidarExtrinsics, Placed, Pose, TrackMap
from ..model.response import FrequencyBand
from .chain import WheelChain
from .factory import band_from
from .frames import Frame
from .points import Cloud, decode_xyz
from .profile import implausible, iso_letter, measured_road_info, odom_speed, profile_frame
from .timing import Warn, frame_time

PREFIX = "preview/"  # the preview's wheel chain: preview/traction/state, preview/traction/advice, …
MIN_SPEED = 0.2  # m/s: slower, the wheel's arrival is too far off to stamp a preview with


@dataclass(frozen=True)
class PreviewConfig:
    """What the preview needs from its parameters (built and validated in one go)."""

    values: dict[str, Any]
    extrinsics: LidarExtrinsics
    band: FrequencyBand

    @classmethod
    def build(cls, values: dict[str, Any]) -> PreviewConfig:
        v = values
        extrinsics = LidarExtrinsics((v["points_x"], v["points_y"], v["points_z"]), (v["points_roll"], v["points_pitch"], v["points_yaw"]))
        if not v["preview_near"] < v["preview_far"]:
            raise RoughtracError(f"preview_near ({v['preview_near']:g} m) must be below preview_far ({v['preview_far']:g} m)")
        if (v["preview_far"] - v["preview_near"]) / v["preview_dx"] < 64:
            raise RoughtracError("the previewed stretch holds fewer than 64 preview_dx bins")
        from .tyre import TyreConfig

        TyreConfig.build(values | {"track_offset": 0.0, "input_margin": 0.0})  # its wheel chain's: validated now
        return cls(dict(values), extrinsics, band_from(values))

    @property
    def length(self) -> float:
        """The previewed stretch [m]."""
        return float(self.values["preview_far"] - self.values["preview_near"])

    @property
    def step(self) -> float:
        """Distance [m] between previews: the ranger windows' own step over the stretch."""
        return self.length * (1.0 - float(self.values["window_overlap"]))


@dataclass(frozen=True)
class PreviewCheck:
    """A preview against the drive-over: the ranger's window ending when the preview said the
    wheel would reach the stretch's end."""

    stamp: float  # s, the actual window's
    distance: float  # m, the preview's
    preview_eta_n: float
    actual_eta_n: float
    preview_class: str
    actual_class: str
    preview_gd: float  # m³
    actual_gd: float

    @property
    def error(self) -> float:
        """η_n previewed − η_n met."""
        return self.preview_eta_n - self.actual_eta_n


class PreviewStage:
    """Clouds and odometry → the track's preview frames; previews checked against the drive-over."""

    def __init__(self, config: PreviewConfig, warn: Warn = lambda _: None) -> None:
        self.config = config
        self.warn = warn
        self.map = self._new_map(config)
        self.odometer = 0.0
        self.pose: tuple[float, Pose, float] | None = None  # (stamp, pose, speed) of the newest odometry
        self.next_at: float | None = None  # odometer [m] at which the next preview is due
        self.sequence = 0
        self.placed = Placed()
        self.clouds = 0
        self.without_pose = 0
        self.without_return = 0
        self.occluded = 0
        self.implausible = 0  # stretches whose PSD is no road: never published
        self.expected: collections.deque[tuple[float, Frame]] = collections.deque(maxlen=200)  # (arrival [s], preview state)
        self.checks: list[PreviewCheck] = []
        self.unmatched = 0

    @staticmethod
    def _new_map(config: PreviewConfig) -> TrackMap:
        v = config.values
        return TrackMap(v["preview_dx"], v["preview_track_y"], v["preview_track_width"] / 2.0)

    def apply(self, config: PreviewConfig) -> None:
        """Adopt new parameters; the returns gathered so far stay unless the track's grid changed."""
        keys = ("preview_dx", "preview_track_y", "preview_track_width", "points_x", "points_y", "points_z", "points_roll",
                "points_pitch", "points_yaw")
        if any(config.values[k] != self.config.values[k] for k in keys):
            self.map = self._new_map(config)
        self.config = config

    def on_odom(self, speed: float, position: tuple[float, float, float],
                orientation: tuple[float, float, float, float] | None, stamp: float) -> None:
        """Odometry: speed [m/s], the base's pose in the odometry frame, stamped ``stamp`` [s]."""
        speed = odom_speed(speed)
        if orientation is None:
            raise RoughtracError("odometry without an orientation cannot place a cloud")
        if self.pose is not None and stamp > self.pose[0]:
            self.odometer += self.pose[2] * (stamp - self.pose[0])  # the distance the ranger's profile integrates too
        self.pose = (stamp, Pose(position, orientation, self.odometer), speed)

    def _pose_at(self, stamp: float) -> tuple[Pose, float] | None:
        """The base's pose at ``stamp`` [s], carried on from the newest odometry at its speed."""
        if self.pose is None or abs(stamp - self.pose[0]) > self.config.values["stale_timeout"]:
            return None
        t, pose, speed = self.pose
        ahead = speed * (stamp - t)
        yaw = heading(pose.orientation)
        moved = (pose.position[0] + ahead * math.cos(yaw), pose.position[1] + ahead * math.sin(yaw), pose.position[2])
        return Pose(moved, pose.orientation, pose.odometer + ahead), speed

    def on_points(self, stamp: float, cloud: Cloud) -> list[Frame]:
        """One cloud stamped ``stamp`` [s]; the preview frames it completes (one when due)."""
        points = decode_xyz(cloud)
        self.clouds += 1
        self.without_return += points.without_return
        located = self._pose_at(stamp)
        if located is None:
            self.without_pose += 1
            if self.without_pose == 1:
                self.warn("points: no odometry within stale_timeout of a cloud: it cannot be placed on the road")
            return []
        pose, speed = located
        v = self.config.values
        self.placed.add(self.map.place(points.xyz, self.config.extrinsics, pose, (v["points_min_range"], v["points_max_range"])))
        if self.next_at is None:
            self.next_at = pose.odometer + self.config.step  # the stretch needs some scans of its own first
        if pose.odometer < self.next_at or speed < MIN_SPEED:
            return []
        self.next_at += self.config.step * max(1, math.ceil((pose.odometer - self.next_at) / self.config.step + 1e-9))
        start, end = pose.odometer + v["preview_near"], pose.odometer + v["preview_far"]
        self.map.forget_before(pose.odometer - v["points_max_range"])
        heights, empty, longest = self.map.profile(start, end, v["preview_max_gap"])
        if heights is None:
            self.occluded += 1
            if self.occluded == 1:
                self.warn(f"points: {longest:.2f} m of the track ahead without returns (occluded or sparse): no preview there")
            return []
        spacing = self.map.dx * heights.size / max(heights.size - empty, 1)
        grid = v["grid_dx"]
        fine = np.interp(np.arange(int(round(self.config.length / grid))) * grid, (np.arange(heights.size) + 0.5) * self.map.dx,
                         heights)
        fit_band = (v["fit_low"], v["fit_high"]) if 0 < v["fit_low"] < v["fit_high"] else None
        info = measured_road_info(fine, grid, fit_band, max(spacing, grid))
        arrival = stamp + v["preview_far"] / speed
        sec = math.floor(arrival)
        frame = profile_frame(info, speed, self.config.band, (int(sec), int(round((arrival - sec) * 1e9)) % 1_000_000_000),
                              self.sequence, distance=end)
        refused = implausible(frame, "preview PSD")
        if refused is not None:
            self.implausible += 1
            if self.implausible == 1:
                self.warn(f"points: the stretch ending at {end:.0f} m not previewed: {refused} (counted in /diagnostics)")
            return []
        self.sequence += 1
        return [frame]

    def expect(self, state: Frame) -> None:
        """The preview's predicted traction/state (stamped with the wheel's arrival)."""
        self.expected.append((frame_time(state), state))

    def on_actual(self, state: Frame) -> PreviewCheck | None:
        """The ranger's traction/state of a stretch the wheel has driven: the preview that said it
        would arrive then (within half a step's time) is checked against it and forgotten."""
        stamp = frame_time(state)
        tolerance = 0.5 * self.config.step / max(state.field("speed"), MIN_SPEED)
        while self.expected and self.expected[0][0] < stamp - tolerance:
            self.expected.popleft()
            self.unmatched += 1  # no window of the ranger ended there
        if not self.expected or abs(self.expected[0][0] - stamp) > tolerance:
            return None
        _, preview = self.expected.popleft()
        check = PreviewCheck(stamp, preview.header.distance, preview.field("eta_n"), state.field("eta_n"),
                             iso_letter(preview.field("iso_class")), iso_letter(state.field("iso_class")),
                             preview.header.gd_n0, state.header.gd_n0)
        self.checks.append(check)
        return check

    def values(self) -> dict[str, Any]:
        """Counts and the previews' errors, for /diagnostics and the replay summary."""
        errors = np.array([c.error for c in self.checks])
        out: dict[str, Any] = {
            "clouds": self.clouds, "returns_used": self.placed.kept, "returns_out_of_range": self.placed.out_of_range,
            "returns_outside_track": self.placed.outside_band, "points_without_return": self.without_return,
            "clouds_without_pose": self.without_pose, "previews": self.sequence, "previews_occluded": self.occluded,
            "previews_implausible": self.implausible,
            "previews_checked": len(self.checks), "previews_unchecked": self.unmatched,
        }
        if self.checks:
            out |= {"eta_n_error_mean": float(errors.mean()), "eta_n_error_max": float(np.abs(errors).max()),
                    "class_agreement": sum(c.preview_class == c.actual_class for c in self.checks) / len(self.checks),
                    "gd_ratio_median": float(np.median([c.preview_gd / c.actual_gd for c in self.checks if c.actual_gd > 0]
                                                       or [math.nan]))}
        return out


class PreviewChain:
    """The preview stage and its own wheel chain (no track delay: the preview's stamp is the arrival)."""

    def __init__(self, config: PreviewConfig, warn: Warn = lambda _: None) -> None:
        self.stage = PreviewStage(config, warn)
        self.wheel = WheelChain(config.values | {"track_offset": 0.0, "input_margin": 0.0}, PREFIX)

    def apply(self, config: PreviewConfig) -> None:
        """Adopt new parameters (a node's run-time set): the stage's, and its wheel chain's tyre."""
        from .tyre import TyreConfig

        self.stage.apply(config)
        tyre = TyreConfig.build(config.values | {"track_offset": 0.0, "input_margin": 0.0})
        self.wheel.envelope.apply(tyre)
        self.wheel.response.apply(tyre)
        self.wheel.efficiency.apply(tyre)

    def on_points(self, stamp: float, cloud: Cloud, now: float) -> list[tuple[str, Frame]]:
        """A cloud: the preview's frames, ``roughness/preview_psd`` first."""
        out: list[tuple[str, Frame]] = []
        for frame in self.stage.on_points(stamp, cloud):
            out.append(("roughness/preview_psd", frame))
            produced = self.wheel.on_profile(frame, now)
            for topic, f in produced:
                if topic == PREFIX + "traction/state":
                    self.stage.expect(f)
            out += produced
        return out

