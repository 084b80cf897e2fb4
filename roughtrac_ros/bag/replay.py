"""``roughtrac replay BAG``: the graph's four stages driven by a bag.

Offline (default) the stages of roughtrac_ros.stages — the code the nodes run — are fed straight
from the bag's messages, in log-time order, with the bag's time as their clock, as fast as the
CPU allows. Their frames, ``traction/eta_n`` and ``traction/state`` go to an MCAP bag stamped
with the input time. ``--live`` publishes the bag over DDS instead (see live.py).
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .. import frames
from ..frames import Frame
from ..model.errors import RoughtracError
from ..model.validity import LEVELS, Validity
from ..pipeline import iso_letter
from ..stages import EfficiencyStage, EnvelopeStage, ProfileConfig, ProfileStage, ResponseStage, TyreConfig
from .cdr import flat
from .io import INPUT_TYPES, BagError, BagReader, BagWriter, build

OUTPUT_TOPICS = {
    "roughness/profile_psd": "std_msgs/msg/Float64MultiArray",
    "roughness/enveloped_psd": "std_msgs/msg/Float64MultiArray",
    "roughness/response_psd": "std_msgs/msg/Float64MultiArray",
    "traction/state": "std_msgs/msg/Float64MultiArray",
    "traction/eta_n": "std_msgs/msg/Float64",
    "traction/measured_state": "std_msgs/msg/Float64MultiArray",
    "traction/measured_dbp_psd": "std_msgs/msg/Float64MultiArray",
    "traction/advice": "std_msgs/msg/Float64MultiArray",
    "traction/measured_eta_n": "std_msgs/msg/Float64",
    "roughness/iri": "std_msgs/msg/Float64MultiArray",
}


@dataclass
class Estimate:
    """One traction estimate of a replay: input log time [ns], η_n and the state it came with."""

    time_ns: int
    sequence: int
    eta_n: float
    state: Frame
    advice: Frame | None = None
    profile: Frame | None = None
    validity: Validity | None = None  # the verdict and its checks (the state's header holds the verdict)

    @property
    def time(self) -> float:
        """Input log time [s]."""
        return self.time_ns * 1e-9


@dataclass
class ReplayResult:
    """What a replay produced."""

    estimates: list[Estimate] = field(default_factory=list)
    measured: list[Frame] = field(default_factory=list)  # measured_state frames, one per measured_rate tick with data
    iri: list[Frame] = field(default_factory=list)  # one per completed IRI segment of the ranger profile
    messages: int = 0
    rejected: Counter = field(default_factory=Counter)
    dropped_readings: int = 0
    wall_seconds: float = 0.0
    bag_seconds: float = 0.0
    output: Path | None = None

    def summary(self) -> dict[str, Any]:
        """Road class, η_n mean and range, throughput."""
        eta = np.array([e.eta_n for e in self.estimates])
        classes = Counter(iso_letter(e.state.field("iso_class")) for e in self.estimates)
        measured = np.array([m.field("eta_n") for m in self.measured])
        verdicts = [LEVELS[int(e.state.header["validity"])] for e in self.estimates]
        valid = np.array([v != "invalid" for v in verdicts], dtype=bool)
        out: dict[str, Any] = {
            "windows": len(self.estimates), "messages": self.messages, "measured_updates": len(self.measured),
            "iri_segments": [{"start_m": f.field("start"), "end_m": f.field("end"), "iri": f.field("iri")} for f in self.iri],
            "iri_mean": float(np.mean([f.field("iri") for f in self.iri])) if self.iri else None,
            "measured_eta_n_mean": float(measured.mean()) if measured.size else None,
            "road_class": classes.most_common(1)[0][0] if classes else "-", "classes": dict(classes),
            "eta_n_mean": float(eta.mean()) if eta.size else math.nan,
            "eta_n_min": float(eta.min()) if eta.size else math.nan,
            "eta_n_max": float(eta.max()) if eta.size else math.nan,
            "validity": {level: sum(1 for v in verdicts if v == level) for level in LEVELS},
            "eta_n_mean_valid": float(eta[valid].mean()) if valid.any() else None,
            "invalid_windows": [{"sequence": e.sequence, "time_s": e.time,
                                 "reasons": e.validity.reasons if e.validity is not None else ""}
                                for e, v in zip(self.estimates, verdicts) if v == "invalid"],
            "rejected": dict(self.rejected), "out_of_range_readings": self.dropped_readings,
            "bag_seconds": self.bag_seconds, "wall_seconds": self.wall_seconds,
            "real_time_factor": self.bag_seconds / self.wall_seconds if self.wall_seconds > 0 else math.inf,
            "messages_per_second": self.messages / self.wall_seconds if self.wall_seconds > 0 else math.inf,
        }
        if self.output is not None:
            out["output"] = str(self.output)
        return out


class Chain:
    """The four stages wired as the graph wires them, clocked by message time."""

    def __init__(self, values: dict[str, Any]) -> None:
        values = dict(values) | {"source": "range"}
        tyre = TyreConfig.build(values)
        self.profile = ProfileStage(ProfileConfig.build(values))
        self.envelope = EnvelopeStage(tyre)
        self.response = ResponseStage(tyre)
        self.efficiency = EfficiencyStage(tyre)
        self.rejected: Counter = Counter()

    TOPICS = ("range", "odom", "tyre_pressure", "joint_states", "drawbar")  # what the graph subscribes to

    def feed(self, topic: str, msg: Any, now: float) -> list[tuple[str, Frame]]:
        """One input message (a cdr.Reading or a full message) at time ``now`` [s]; the frames it
        produced: the measured ticks due before it (as the node's timer would have run them), then
        the chain's frames if it completed a profile window."""
        out = [(frames.layout(name).topic, frame) for tick in self.efficiency.ticks_until(now)
               for name, frame in self.efficiency.measured_frames(tick)]
        r = flat(topic, msg)
        try:
            if topic == "range":
                for name, frame in self.profile.on_range(r.stamp, float(r.range), float(r.min_range), float(r.max_range), now):
                    out += self._downstream(frame, now) if name == "profile_psd" else [(frames.layout(name).topic, frame)]
            elif topic == "odom":
                self.profile.on_odom(math.hypot(r.vx, r.vy), now, r.stamp)
                self.efficiency.on_odom(math.hypot(r.vx, r.vy), now, r.stamp)
            elif topic == "drawbar":
                self.efficiency.on_drawbar(float(r.force_x), now, r.stamp)
            elif topic == "joint_states":
                self.efficiency.on_joints(r.name, r.velocity, r.effort, now, r.stamp)
            elif topic == "tyre_pressure":
                self.envelope.on_pressure(float(r.fluid_pressure), now, r.stamp)
        except RoughtracError:
            self.rejected[topic] += 1  # a bad message is counted and skipped, as the nodes do
        return out

    def _downstream(self, profile: Frame, now: float) -> list[tuple[str, Frame]]:
        """The rest of the chain for one profile frame; a stage that refuses a frame counts it
        under its input topic, as its node does, and the frame goes no further."""
        out = [("roughness/profile_psd", profile)]
        try:
            enveloped = self.envelope.process(profile, now)
        except RoughtracError:
            self.rejected["profile_psd"] += 1
            return out
        response = self.response.process(enveloped)
        out += [("roughness/enveloped_psd", enveloped), ("roughness/response_psd", response)]
        try:
            pred, state = self.efficiency.process(response, now)
        except RoughtracError:
            self.rejected["response_psd"] += 1
            return out
        out.append(("traction/state", state))
        try:
            extras = self.efficiency.extras(response, pred)
        except RoughtracError:
            self.rejected["advice"] += 1
            return out
        return out + [(frames.layout(name).topic, frame) for name, frame in extras]


class Progress:
    """A one-line progress bar on a terminal (silent elsewhere)."""

    def __init__(self, total: int, stream: TextIO | None = None, enabled: bool | None = None) -> None:
        stream = sys.stderr if stream is None else stream  # at call time: tests swap sys.stderr
        self.total, self.stream = max(total, 1), stream
        self.enabled = stream.isatty() if enabled is None else enabled
        self._last = 0.0
        self._start = time.perf_counter()

    def update(self, done: int) -> None:
        """Redraw at most ten times a second."""
        now = time.perf_counter()
        if not self.enabled or now - self._last < 0.1:
            return
        self._last = now
        share = min(done / self.total, 1.0)
        bar = "#" * int(30 * share)
        rate = done / max(now - self._start, 1e-9)
        self.stream.write(f"\rreplay [{bar:<30}] {share * 100:5.1f} %  {done}/{self.total} msgs  {rate:,.0f} msg/s")
        self.stream.flush()

    def close(self) -> None:
        """End the line."""
        if self.enabled:
            self.update(self.total)
            self.stream.write("\n")


def frame_message(store: Any, frame: Frame) -> Any:
    """A rosbags std_msgs/Float64MultiArray of ``frame`` (the codec's wire layout)."""
    dims, offset, data = frames.to_arrays(frame)
    layout = build(store, "std_msgs/msg/MultiArrayLayout", data_offset=offset,
                   dim=[build(store, "std_msgs/msg/MultiArrayDimension", label=lab, size=s, stride=st) for lab, s, st in dims])
    return build(store, "std_msgs/msg/Float64MultiArray", layout=layout, data=np.asarray(data, dtype=np.float64))


def write_frames(writer: BagWriter, time_ns: int, produced: list[tuple[str, Frame]]) -> None:
    """Write a chain's frames, with the Float64 η_n topics beside their states."""
    for out_topic, frame in produced:
        writer.write(f"/{out_topic}", OUTPUT_TOPICS[out_topic], time_ns, frame_message(writer.store, frame))
        scalar = {"traction/state": "traction/eta_n", "traction/measured_state": "traction/measured_eta_n"}.get(out_topic)
        if scalar is not None:
            writer.write(f"/{scalar}", OUTPUT_TOPICS[scalar], time_ns,
                         build(writer.store, "std_msgs/msg/Float64", data=float(frame.field("eta_n"))))


def replay_offline(bag: str | Path, out: str | Path | None, values: dict[str, Any], progress: bool | None = None,
                   overwrite: bool = False) -> ReplayResult:
    """Run the chain over ``bag``; write frames and estimates to ``out`` (MCAP) unless None."""
    chain = Chain(values)
    result = ReplayResult()
    with BagReader(bag, {t: INPUT_TYPES[t] for t in Chain.TOPICS}) as reader:
        reader.require(["range"])
        result.bag_seconds = reader.duration_s
        writer = BagWriter(out, "mcap", overwrite=overwrite) if out is not None else None
        bar = Progress(reader.message_count, enabled=progress)
        start = time.perf_counter()
        try:
            i = -1
            for i, (topic, _, time_ns, msg) in enumerate(reader.decoded()):
                produced = chain.feed(topic, msg, time_ns * 1e-9)
                if produced:
                    by_topic = dict(produced)
                    state = by_topic.get("traction/state")
                    if state is not None:
                        result.estimates.append(Estimate(time_ns, int(state.header["sequence"]), state.field("eta_n"), state,
                                                         by_topic.get("traction/advice"), by_topic["roughness/profile_psd"],
                                                         chain.efficiency.validity))
                    result.measured += [f for t, f in produced if t == "traction/measured_state"]
                    result.iri += [f for t, f in produced if t == "roughness/iri"]
                    if writer is not None:
                        write_frames(writer, time_ns, produced)
                if i % 2000 == 0:
                    bar.update(i)
            result.messages = i + 1
            if not result.estimates:
                raise BagError(f"{bag}: no profile window completed in {result.messages} messages: its range readings do not "
                               f"cover one window_length ({values['window_length']:g} m) of travel, or were all rejected "
                               f"({chain.profile.dropped_readings} out of range, {dict(chain.rejected) or 'none'} dropped)")
        except BaseException:
            if writer is not None:
                writer.abort()
            raise
        result.wall_seconds = time.perf_counter() - start
        bar.close()
        if writer is not None:
            result.output = writer.close()
    result.rejected = chain.rejected
    result.dropped_readings = chain.profile.dropped_readings
    return result
