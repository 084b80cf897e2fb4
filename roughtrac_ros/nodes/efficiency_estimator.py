"""efficiency_estimator: ``roughness/response_psd`` → E[DBP], σ_DBP, η, η_n on ``traction/eta_n``
and ``traction/state``.

Slip and torque from ``joint_states`` (velocity [rad/s] and effort [N·m] of ``wheel_joint``; slip
from the rolling radius, eq. 4.5) when fresh, else the ``slip`` and ``torque`` parameters
(torque 0 → the torque-slip model).
"""

from __future__ import annotations

import math
import sys
from typing import Any

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from .. import frames
from ..model.errors import RoughtracError
from ..pipeline import iso_letter, near_resonance, resonance_ratio, traction
from .common import OK, SENSOR_QOS, WARN, Latest, RateMeter, RoughtracNode, spin_main, topic
from .params import COMMON, OPERATING, TYRE, tyre_from

MAX_SLIP = 0.99


class EfficiencyEstimator(RoughtracNode):
    """Publishes the predicted nominal tractive efficiency of each response frame."""

    PARAMETERS = TYRE | COMMON | OPERATING

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("efficiency_estimator", **kwargs)
        self.frames_in = RateMeter()
        self.last: dict[str, Any] | None = None
        self.slip_clamped = 0
        self.wheel = Latest(self, "joint_states", "slip")
        self.eta_pub = self.publisher(Float64, "traction/eta_n")
        self.state_pub = self.publisher(Float64MultiArray, topic("traction_state"))
        self.subscription(Float64MultiArray, topic("response_psd"), self._on_frame)
        self.subscription(JointState, "joint_states", self._on_joints, SENSOR_QOS)

    def build(self, values: dict[str, Any]) -> dict[str, Any]:
        tyre = tyre_from(values)
        tyre.at(values["inflation_pressure"])  # the laws must hold where the graph works
        return {"tyre": tyre}

    def _on_joints(self, msg: JointState) -> None:
        name = self.p["wheel_joint"]
        if name not in msg.name:
            return  # another joint's message: not ours to judge
        i = list(msg.name).index(name)
        omega = msg.velocity[i] if i < len(msg.velocity) else float("nan")
        effort = msg.effort[i] if i < len(msg.effort) else float("nan")
        if not math.isfinite(omega):
            raise RoughtracError(f"joint {name} has no finite velocity")
        self.wheel.update((abs(omega), effort if math.isfinite(effort) and effort > 0.0 else None))

    def operating_point(self, speed: float, pressure: float) -> tuple[float, float | None, str]:
        """(slip, torque or None, source) at the frame's speed [m/s] and pressure [Pa]."""
        wheel, source = self.wheel.get()
        if source != "topic":
            torque = self.p["torque"] if self.p["torque"] > 0.0 else None
            return self.p["slip"], torque, source
        omega, torque = wheel
        rolling = float(self.tyre.at(pressure).rolling_radius)
        if omega <= 0.0:
            raise RoughtracError("wheel at rest: no slip defined")
        slip = 1.0 - speed / (rolling * omega)  # eq. 4.5
        if not 0.0 <= slip <= MAX_SLIP:
            self.slip_clamped += 1
            slip = min(max(slip, 0.0), MAX_SLIP)
        return slip, torque, source

    def _on_frame(self, msg: Float64MultiArray) -> None:
        frame = frames.decode(msg, "response_psd")
        self.frames_in.tick()
        slip, torque, source = self.operating_point(frame.header["speed"], frame.header["inflation_pressure"])
        pred, state = traction(frame, self.tyre, slip, torque)
        self.state_pub.publish(frames.encode(state))
        self.eta_pub.publish(Float64(data=float(pred.eta_n)))
        self.last = {"header": frame.header, "prediction": pred, "wheel_source": source}

    def diagnostic_values(self) -> tuple[bytes, str, dict[str, Any]]:
        values: dict[str, Any] = {"frames_in": self.frames_in.count, "frame_rate_hz": self.frames_in.rate,
                                  "joint_states_stale_events": self.wheel.stale_events, "slip_clamped": self.slip_clamped}
        if self.last is None:
            return OK, "waiting for response_psd", values
        h, pred = self.last["header"], self.last["prediction"]
        values |= {"eta_n": float(pred.eta_n), "eta": float(pred.eta), "dbp_mean_n": float(pred.dbp_mean),
                   "dbp_std_n": float(pred.dbp_std), "slip": float(pred.slip), "torque_nm": float(pred.torque),
                   "wheel_source": self.last["wheel_source"], "iso_class": iso_letter(h["iso_class"])}
        ratio = resonance_ratio(h, self.tyre)
        if near_resonance(ratio):
            return WARN, f"near vertical resonance (V/λ = {ratio:.2f} f_n): η_n {float(pred.eta_n):.3f}", values
        if self.last["wheel_source"] == "stale":
            return WARN, "joint_states stale: using parameters slip and torque", values
        return OK, f"η_n {float(pred.eta_n):.3f} on class {iso_letter(h['iso_class'])}", values


def main(args: list[str] | None = None) -> int:
    """Console script ``efficiency_estimator``."""
    return spin_main(EfficiencyEstimator, args if args is not None else sys.argv)


if __name__ == "__main__":
    sys.exit(main())
