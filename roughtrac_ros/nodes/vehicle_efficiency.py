"""vehicle_efficiency: the driven wheels' ``<wheel>/traction/state`` → the vehicle's η_n.

At every tick of ``vehicle_rate`` (on the node's clock: the bag's on use_sim_time), publishes
``vehicle/state`` (η_n, η and the power sums over the wheels named in ``wheels``, each at its
latest state), ``vehicle/wheels`` (those states as a table of named rows) and ``vehicle/eta_n``
(std_msgs/Float64). The logic is roughtrac_ros.graph.vehicle.VehicleStage.
"""

from __future__ import annotations

if __name__ == "__main__":  # run with python -m: take SIGINT/SIGTERM before the heavy imports (shutdown.py)
    from roughtrac_ros.nodes.shutdown import install_stop_handlers

    install_stop_handlers()

import functools
import sys
from typing import Any

from std_msgs.msg import Float64, Float64MultiArray

from ..graph import frames
from ..graph.vehicle import VehicleStage
from ..model.errors import RoughtracError
from ..model.validity import CAUTION, INVALID, verdict_name
from .codec import encode
from .common import ERROR, OK, WARN, NodeLogic, RateMeter, node_classes
from .params import COMMON, VEHICLE


class VehicleEfficiencyLogic(NodeLogic[VehicleStage, tuple[tuple[str, ...], float, float]]):
    """Combines the driven wheels' traction into the vehicle's."""

    NAME = "vehicle_efficiency"
    PARAMETERS = VEHICLE | COMMON

    def build(self, values: dict[str, Any]) -> dict[str, Any]:
        wheels = tuple(values["wheels"])
        if self._stage is not None and wheels != self.stage.wheels:
            raise RoughtracError("wheels is read at start: restart the node to change the vehicle's wheels")
        VehicleStage(wheels)  # raises for an empty list
        return {"_config": (wheels, float(values["vehicle_rate"]), float(values["vehicle_max_age"]))}

    def make_stage(self, config: tuple[tuple[str, ...], float, float]) -> VehicleStage:
        return VehicleStage(*config)

    def reconfigured(self, old: dict[str, Any]) -> None:
        if old.get("vehicle_rate") != self.p["vehicle_rate"] and self._tick_timer is not None:
            self._tick_timer.timer_period_ns = int(1e9 / self.p["vehicle_rate"])

    def create_interfaces(self) -> None:
        self.windows = RateMeter()
        self.state_pub = self.publisher(Float64MultiArray, frames.layout("vehicle_state").topic)
        self.wheels_pub = self.publisher(Float64MultiArray, frames.layout("vehicle_wheels").topic)
        self.eta_pub = self.publisher(Float64, "vehicle/eta_n")
        for wheel in self.stage.wheels:
            self.subscription(Float64MultiArray, f"{wheel}/{frames.layout('traction_state').topic}",
                              functools.partial(self._on_state, wheel), frames=True)
        self._tick_timer = self.timer(1.0 / self.stage.rate, self._on_tick, "vehicle tick")

    _tick_timer: Any = None

    def _on_state(self, wheel: str, msg: Float64MultiArray) -> None:
        self.stage.on_state(wheel, frames.decode(msg, "traction_state"))
        self._on_tick()  # a late state may settle a tick that is due

    def _on_tick(self) -> None:
        if not self.active:
            return
        self._publish(self.stage.due(self.now()))

    def _publish(self, produced: list[tuple[str, frames.Frame]]) -> None:
        for name, frame in produced:
            if name == "vehicle/state":
                self.state_pub.publish(encode(frame))
                self.eta_pub.publish(Float64(data=float(frame.field("eta_n"))))
                self.windows.tick()
            else:
                self.wheels_pub.publish(encode(frame))

    def diagnostic_values(self) -> tuple[Any, str, dict[str, Any]]:
        stage = self.stage
        values: dict[str, Any] = {"wheels": ", ".join(stage.wheels), "states_out": self.windows.count,
                                  "state_rate_hz": self.windows.rate, "ticks_skipped": stage.skipped}
        if stage.last is None:
            return OK, f"waiting for every wheel's traction/state ({', '.join(stage.wheels)})", values
        vehicle, table = stage.last
        values |= {"eta_n": vehicle.field("eta_n"), "eta": vehicle.field("eta"), "power_in_w": vehicle.field("power_in"),
                   "power_out_w": vehicle.field("power_out")}
        values |= {f"eta_n_{name}": float(e) for name, e in zip(table.labels, table.column("eta_n"))}
        verdict = verdict_name(vehicle.header.validity)
        worst = [n for n, v in zip(table.labels, table.column("validity")) if verdict_name(v) == verdict]
        if verdict == INVALID:
            return ERROR, f"vehicle η_n {vehicle.field('eta_n'):.3f}, but the model is invalid at {', '.join(worst)}", values
        if verdict == CAUTION:
            return WARN, f"vehicle η_n {vehicle.field('eta_n'):.3f} with caution at {', '.join(worst)}", values
        if stage.skipped:
            return WARN, f"{stage.skipped} ticks without a state of every wheel younger than vehicle_max_age", values
        return OK, f"vehicle η_n {vehicle.field('eta_n'):.3f} over {len(table.labels)} driven wheels ({verdict})", values


VehicleEfficiency, ManagedVehicleEfficiency, main = node_classes(VehicleEfficiencyLogic)


if __name__ == "__main__":
    sys.exit(main())
