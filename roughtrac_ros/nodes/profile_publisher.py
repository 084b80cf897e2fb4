"""profile_publisher: a road profile's PSD on ``roughness/profile_psd``.

Sources (parameter ``source``): ``synthetic`` (an ISO class, Go/n or a sine, as its exact PSD or
as a generated profile measured window by window), ``file`` (a CSV/NPY profile driven over at
the current speed) and ``range`` (a downward ranger on ``range`` with speed from ``odom``).
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Range
from std_msgs.msg import Float64MultiArray

from .. import frames
from ..model.errors import RoughtracError
from ..model.iso8608 import check_class
from ..model.profile import load_profile, random_profile, sine_profile
from ..model.road import PowerLawRoad, Road, SineRoad, SmoothRoad
from ..model.stream import ProfileStream
from ..pipeline import RoadInfo, analytic_road_info, iso_letter, measured_road_info, profile_frame
from .common import OK, RANGE_QOS, SENSOR_QOS, WARN, Latest, RateMeter, RoughtracNode, spin_main, topic
from .params import BAND, COMMON, OPERATING, PROFILE, band_from

SYNTHETIC_LENGTH = 2000.0  # m of generated profile for synthetic_mode 'profile' (looped)


def road_from(values: dict[str, Any]) -> Road:
    """The synthetic road the parameters describe."""
    if values["sine_amplitude"] > 0.0:
        return SineRoad(values["sine_amplitude"], values["sine_wavelength"])
    if values["road_class"] == "smooth":
        return SmoothRoad()
    if values["road_class"]:
        return PowerLawRoad.from_class(check_class(values["road_class"]))
    return PowerLawRoad(values["road_go"], values["road_n"])


class ProfilePublisher(RoughtracNode):
    """Publishes profile PSD frames from a synthetic road, a profile file or a live ranger."""

    PARAMETERS = PROFILE | BAND | COMMON | {"speed": OPERATING["speed"]}

    def __init__(self, **kwargs: Any) -> None:
        self._timer = None
        self.sequence = 0
        self.dropped_readings = 0
        self.info: RoadInfo | None = None
        super().__init__("profile_publisher", **kwargs)
        self.frames_out = RateMeter()
        self.ranges_in = RateMeter()
        self.pub = self.publisher(Float64MultiArray, topic("profile_psd"))
        self.odom = Latest(self, "odom", "speed")
        self.subscription(Odometry, "odom", self._on_odom, SENSOR_QOS)
        self._range_sub = None
        self._restart_timer()

    # ---------------------------------------------------------------- configuration
    def build(self, values: dict[str, Any]) -> dict[str, Any]:
        band_from(values)
        built: dict[str, Any] = {
            "_stream": ProfileStream(values["grid_dx"], values["window_length"], values["window_overlap"]),
            "_profile": None,
            "_road_info": None,
            "_fit_band": (values["fit_low"], values["fit_high"]) if 0 < values["fit_low"] < values["fit_high"] else None,
        }
        source = values["source"]
        if source == "synthetic":
            road = road_from(values)
            built["_road_info"] = analytic_road_info(road)
            if values["synthetic_mode"] == "profile":
                built["_profile"] = self._generate(road, values)
        elif source == "file":
            if not values["profile_file"]:
                raise RoughtracError("source 'file' needs profile_file")
            heights, dx = load_profile(values["profile_file"], values["profile_dx"] or None)
            if heights.size * dx < values["window_length"]:
                raise RoughtracError(f"profile_file is {heights.size * dx:g} m, shorter than window_length {values['window_length']:g} m")
            built["_profile"] = (heights, dx)
        return built

    def _generate(self, road: Road, values: dict[str, Any]) -> tuple[np.ndarray, float]:
        dx = values["grid_dx"]
        if isinstance(road, PowerLawRoad):
            return random_profile(SYNTHETIC_LENGTH, dx, road.go, road.n, seed=values["seed"], band=(0.01, 0.5 / dx)), dx
        if isinstance(road, SineRoad):
            return sine_profile(SYNTHETIC_LENGTH, dx, road.amplitude, road.wavelength), dx
        return np.zeros(int(SYNTHETIC_LENGTH / dx)), dx

    def configured(self) -> None:
        self._cursor = 0.0
        if self._timer is not None:
            self._restart_timer()

    def _restart_timer(self) -> None:
        """Timer for synthetic/file sources, the ranger subscription for 'range' (only what is used)."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if self.p["source"] != "range":
            self._timer = self.create_timer(1.0 / self.p["publish_rate"], self._on_timer)
            if self._range_sub is not None:
                self.destroy_subscription(self._range_sub)
                self._range_sub = None
        elif self._range_sub is None:
            self._range_sub = self.subscription(Range, "range", self._on_range, RANGE_QOS)

    # ---------------------------------------------------------------- inputs
    def _on_odom(self, msg: Odometry) -> None:
        v = msg.twist.twist.linear
        speed = math.hypot(v.x, v.y)
        if not math.isfinite(speed):
            raise RoughtracError(f"odom speed is {speed}")
        self.odom.update(speed)

    def current_speed(self) -> tuple[float, str]:
        """Speed [m/s] from odom if fresh, else the parameter."""
        return self.odom.get()

    def _on_range(self, msg: Range) -> None:
        self.ranges_in.tick()
        r = msg.range
        if not math.isfinite(r) or r < msg.min_range or r > msg.max_range:
            self.dropped_readings += 1  # out of the sensor's range: not a height
            return
        speed, _ = self.current_speed()
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        window = self._stream.add(t, -r, speed)  # a downward ranger: farther ground is lower
        if window is not None:
            info = measured_road_info(window.heights, window.dx, self._fit_band)
            self._publish(info, window.speed, (msg.header.stamp.sec, msg.header.stamp.nanosec))

    def _on_timer(self) -> None:
        speed, _ = self.current_speed()
        stamp = self.get_clock().now().to_msg()
        try:
            info = self._road_info if self._profile is None else self._window_from_profile(speed)
            self._publish(info, speed, (stamp.sec, stamp.nanosec))
        except RoughtracError as exc:
            self.reject("profile window", exc)

    def _window_from_profile(self, speed: float) -> RoadInfo:
        heights, dx = self._profile
        count = int(round(self.p["window_length"] / dx))
        start = int(self._cursor / dx) % heights.size
        idx = (start + np.arange(count)) % heights.size
        self._cursor += speed / self.p["publish_rate"]  # drive on by one tick's distance
        return measured_road_info(heights[idx], dx, self._fit_band)

    def _publish(self, info: RoadInfo, speed: float, stamp: tuple[int, int]) -> None:
        frame = profile_frame(info, speed, band_from(self.p), stamp, self.sequence)
        self.pub.publish(frames.encode(frame))
        self.info = info
        self.sequence += 1
        self.frames_out.tick()

    # ---------------------------------------------------------------- diagnostics
    def diagnostic_values(self) -> tuple[bytes, str, dict[str, Any]]:
        _, speed_source = self.current_speed()
        values: dict[str, Any] = {
            "source": self.p["source"], "frames_published": self.frames_out.count, "frame_rate_hz": self.frames_out.rate,
            "speed_source": speed_source, "odom_stale_events": self.odom.stale_events,
        }
        if self.p["source"] == "range":
            values |= {"range_rate_hz": self.ranges_in.rate, "out_of_range_readings": self.dropped_readings,
                       "profile_restarts": self._stream.resets}
        level, message = OK, "publishing"
        if self.info is not None:
            values |= {"iso_class": iso_letter(self.info.iso_class), "road_go_m3": self.info.go, "road_n": self.info.n,
                       "gd_n0_m3": self.info.gd_n0}
            message = f"road class {iso_letter(self.info.iso_class)}"
        if speed_source == "stale":
            level, message = WARN, "odom stale: using parameter speed"
        if self.p["source"] == "range" and self.frames_out.rate == 0.0:
            level, message = WARN, "waiting for range/odom data"
        return level, message, values


def main(args: list[str] | None = None) -> int:
    """Console script ``profile_publisher``."""
    return spin_main(ProfilePublisher, args if args is not None else sys.argv)


if __name__ == "__main__":
    sys.exit(main())
