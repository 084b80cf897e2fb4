"""The live view (graph/view.py, live_view.py, nodes/view.py): named-field JSON messages against
their schemas, the cab page's words and banner, and Foxglove's protocol spoken as a client."""

from __future__ import annotations

import asyncio
import json
import math
import struct

import numpy as np
import pytest

from roughtrac_ros.graph import frames
from roughtrac_ros.graph.frames import new_header, state_frame, table_frame
from roughtrac_ros.graph.view import DIAGNOSTICS_SCHEMA, CabView, advice_words, message, schema

from needs import needs, optional

TYPES = {"number": (int, float), "integer": int, "string": str, "array": list, "object": dict, "null": type(None)}


def conforms(value, spec) -> bool:
    """Whether ``value`` is of the JSON schema ``spec`` (the subset our schemas use)."""
    kinds = spec.get("type")
    if kinds is not None:
        kinds = [kinds] if isinstance(kinds, str) else kinds
        if not any(isinstance(value, TYPES[k]) and not (k in ("number", "integer") and isinstance(value, bool)) for k in kinds):
            return False
    if "enum" in spec and value not in spec["enum"]:
        return False
    if isinstance(value, dict) and "properties" in spec:
        if set(value) - set(spec["properties"]) and "additionalProperties" not in spec:
            return False
        return all(conforms(v, spec["properties"][k]) for k, v in value.items() if k in spec["properties"])
    if isinstance(value, list) and "items" in spec:
        return all(conforms(v, spec["items"]) for v in value)
    return True


def _state(eta_n=0.71, validity=0.0, stamp=(100, 5)) -> frames.Frame:
    h = new_header(stamp_sec=stamp[0], stamp_nanosec=stamp[1], sequence=3, speed=5.0, inflation_pressure=137.9e3, slip=0.2,
                   gd_n0=2.6e-4, iso_class=2, validity=validity)
    lay = frames.layout("traction_state")
    values = {c.name: 1.0 for c in lay.columns} | {"eta_n": eta_n, "iso_class": 2.0, "inflation_pressure": 137.9e3}
    return state_frame("traction_state", h, **values)


def _frame_of(layout: str) -> frames.Frame:
    lay = frames.layout(layout)
    h = new_header(stamp_sec=7, stamp_nanosec=9, sequence=1, speed=4.0, validity=1.0, iso_class=3)
    if lay.axis is None:
        return state_frame(layout, h, **({c.name: 0.5 for c in lay.columns} | ({"iso_class": 3.0} if layout == "traction_state" else {})))
    rows = np.linspace(0.1, 10.0, 5)
    if lay.row_labels:
        return table_frame(layout, h, np.arange(2.0), ("front", "rear"), **{c.name: np.full(2, 0.7) for c in lay.columns})
    return table_frame(layout, h, rows, **{c.name: rows**-2 for c in lay.columns})


@pytest.mark.parametrize("layout", sorted(frames.definitions().layouts))
def test_every_output_is_a_named_field_message_of_its_schema(layout):
    msg = message(layout, _frame_of(layout))
    json.dumps(msg, allow_nan=False)  # JSON proper: a missing value is null, never NaN
    assert conforms(msg, schema(layout)), msg
    assert msg["stamp"] == {"sec": 7, "nsec": 9} and msg["verdict"] == "caution" and msg["road_class"] == "D"


def test_the_traction_state_has_the_fields_an_engineer_looks_for():
    msg = message("traction_state", _state(), {"check_lift_off": "ok (0.01, limit 0.05)"})
    for name in ("eta_n", "eta", "dbp_mean", "dbp_std", "speed", "pressure", "slip", "torque", "omega", "verdict",
                 "road_class", "gd_n0", "checks", "lift_off_probability"):
        assert name in msg and name in schema("traction_state")["properties"], name
    assert msg["pressure"] == 137.9e3 and msg["road_class"] == "C" and msg["checks"]["check_lift_off"].startswith("ok")
    psd = message("response_psd", _frame_of("response_psd"))
    assert psd["frequency_unit"] == "Hz" and psd["density_unit"] == "m^2/Hz" and len(psd["frequency"]) == len(psd["density"]) == 5
    assert message("profile_psd", _frame_of("profile_psd"))["frequency_unit"] == "c/m"
    wheels = message("vehicle_wheels", _frame_of("vehicle_wheels"))["wheels"]
    assert [w["name"] for w in wheels] == ["front", "rear"] and wheels[0]["eta_n"] == 0.7


def test_advice_in_words():
    advice = {"best_pressure": 180e3, "eta_n_gain": 0.031, "resonance_speed_low": 2.8, "resonance_speed_high": 3.8,
              "optimum_slip": 0.12}
    assert advice_words(advice, 250e3) == ["lower pressure to 180 kPa: η_n +0.031", "avoid 2.8–3.8 m/s", "best slip 12 %"]
    assert advice_words(advice | {"resonance_speed_low": 0.0, "resonance_speed_high": 0.0}, 150e3)[0].startswith("raise")
    assert advice_words({"best_pressure": None, "eta_n_gain": None, "optimum_slip": None}, 1e5) == []


def test_the_cab_page_banner_says_stale_inputs_and_where_the_model_does_not_hold():
    cab = CabView(stale_after=3.0)
    assert cab.snapshot(0.0)["banner"] == "waiting for traction states"
    for k in range(400):
        cab.on_frame("traction/state", _state(0.7 + k * 1e-4, stamp=(100 + k, 0)), 100.0 + k)
    s = cab.snapshot(500.0)
    assert s["eta_n"] == pytest.approx(0.7399) and s["banner"] == "" and s["road_class"] == "C"
    assert len(s["history"]) == 301 and s["history"][0][0] == -300.0  # the last 5 minutes
    assert "inputs stale" in cab.snapshot(504.0)["banner"]
    cab.on_frame("traction/state", _state(0.5, validity=2.0, stamp=(600, 0)), 600.0)
    cab.on_reasons("lift-off: the tyre leaves the ground")
    assert cab.snapshot(600.5)["banner"] == "the model does not hold here: lift-off: the tyre leaves the ground — do not trust η_n"
    cab.on_frame("preview/traction/state", _state(0.9, stamp=(610, 0)), 601.0)  # the lidar's preview is not a wheel
    cab.on_frame("front_left/traction/state", _state(0.66, stamp=(601, 0)), 601.0)
    assert cab.snapshot(601.0)["wheels"] == [{"name": "front_left", "eta_n": 0.66, "verdict": "ok"}]
    assert math.isfinite(cab.snapshot(601.0)["eta_n"])


# ------------------------------------------------------------------------------- over DDS and WebSocket
ros_helpers = optional("ros_helpers", "rclpy")  # None without them: the test that needs them says so
websockets = optional("websockets")


async def _foxglove_session(port: int, want: set[str], count: int, timeout: float = 20.0) -> tuple[dict, dict, list]:
    """Connect as a Foxglove client: serverInfo, the advertised channels, then ``count`` messages of
    the channels whose topic is in ``want`` (subscribed as they are advertised)."""
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                                  max_size=2**24) as ws:
        info, channels, got = None, {}, []
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while len(got) < count and loop.time() < deadline:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - loop.time()))
            except asyncio.TimeoutError:
                break
            if isinstance(raw, str):
                op = json.loads(raw)
                if op["op"] == "serverInfo":
                    info = op
                elif op["op"] == "advertise":
                    subs = []
                    for ch in op["channels"]:
                        channels[ch["id"]] = ch
                        if ch["topic"] in want:
                            subs.append({"id": ch["id"], "channelId": ch["id"]})
                    if subs:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif raw[0] == 1:  # message data: opcode, subscription id, log time, payload
                sub, log_time = struct.unpack_from("<IQ", raw, 1)
                got.append((channels[sub]["topic"], log_time, json.loads(raw[13:])))
        return info, channels, got


@needs("rclpy", "websockets")
def test_foxglove_clients_see_the_advertised_schemas_and_the_published_states():
    from std_msgs.msg import Float64MultiArray

    from roughtrac_ros.nodes.codec import encode
    from roughtrac_ros.nodes.common import FRAME_QOS
    from roughtrac_ros.nodes.view import View

    graph = ros_helpers.Graph()
    try:
        node = graph.add(View, view_port=0, view_http_port=0)
        probe = ros_helpers.Probe(graph.context)
        graph.nodes.append(probe)
        graph.executor.add_node(probe)
        pubs = {t: probe.publisher(Float64MultiArray, t, FRAME_QOS) for t in ("traction/state", "front_left/traction/state")}
        assert graph.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 10.0)
        states = [_state(0.70 + 0.01 * k, stamp=(1000 + k, 500)) for k in range(6)]
        result: dict = {}

        async def client() -> None:
            try:
                result["session"] = await _foxglove_session(node.foxglove.port, {"/traction/state", "/front_left/traction/state"}, 6)
            except BaseException as exc:  # said by the assertion below, not lost in the thread
                result["error"] = repr(exc)

        import threading

        thread = threading.Thread(target=lambda: asyncio.run(client()))
        thread.start()
        graph.spin_for(1.0)  # the client connects; the channels exist once a first message made them
        for k, state in enumerate(states):
            pubs["traction/state"].publish(encode(state))
            if k % 2 == 0:
                pubs["front_left/traction/state"].publish(encode(state))
            graph.spin_for(0.3)
        deadline = 0
        while thread.is_alive() and deadline < 100:
            graph.spin_for(0.1)
            deadline += 1
        thread.join(5.0)
        assert "session" in result, result
        info, channels, got = result["session"]
        assert info is not None and not {"clientPublish", "services", "parameters"} & set(info.get("capabilities", []))
        by_topic = {ch["topic"]: ch for ch in channels.values()}
        ch = by_topic["/traction/state"]
        assert ch["encoding"] == "json" and json.loads(ch["schema"]) == schema("traction_state")
        assert "/front_left/traction/state" in by_topic  # a wheel's own channel
        single = [(t, m) for topic, t, m in got if topic == "/traction/state"]
        assert single, got
        sent = {(s.header.stamp_sec, s.header.stamp_nanosec): s for s in states}
        for log_time, msg in single:
            s = sent[(msg["stamp"]["sec"], msg["stamp"]["nsec"])]
            assert log_time == int(s.header.stamp_sec) * 10**9 + int(s.header.stamp_nanosec)  # the frame's own stamp
            assert msg["eta_n"] == s.field("eta_n") and conforms(msg, schema("traction_state"))
        assert conforms({"stamp": {"sec": 1, "nsec": 2}, "status": []}, DIAGNOSTICS_SCHEMA)
    finally:
        graph.close()


def _paths(node) -> list[str]:
    """Every message path in a Foxglove layout (a string naming a /topic and perhaps .fields)."""
    if isinstance(node, dict):
        return [p for key, value in node.items() if key not in ("layout",) for p in _paths(value)]
    if isinstance(node, list):
        return [p for item in node for p in _paths(item)]
    return [node] if isinstance(node, str) and node.startswith("/") else []


def test_every_path_of_the_foxglove_layout_names_a_channel_field_we_publish(tmp_path):
    """config/foxglove/roughtrac.json reads only what the view's channels (and the replay's view
    MCAP) carry: each /topic is a channel, each .field in its schema; the panels are all placed."""
    from pathlib import Path

    from roughtrac_ros.graph.view import layout_of

    doc = json.loads((Path(__file__).resolve().parents[1] / "config" / "foxglove" / "roughtrac.json").read_text())
    paths = _paths(doc["configById"])
    assert len(paths) >= 12
    for path in paths:
        topic, _, fields = path.partition(".")
        spec = DIAGNOSTICS_SCHEMA if topic == "/diagnostics" else schema(layout_of(topic) or "missing")
        for name in [f for f in fields.split(".") if f]:
            assert name in spec["properties"], path
            spec = spec["properties"][name]
            spec = spec.get("items", spec)
    placed = json.dumps(doc["layout"])
    assert all(f'"{panel}"' in placed for panel in doc["configById"])


def test_a_replay_writes_the_view_channels_to_an_mcap_for_foxglove(tmp_path):
    pytest.importorskip("foxglove")
    pytest.importorskip("rosbags")
    from pathlib import Path

    from roughtrac_ros.bag.mcap import McapFile
    from roughtrac_ros.bag.replay import replay_offline
    from roughtrac_ros.graph.config import defaults

    bag = Path(__file__).resolve().parents[1] / "bags" / "rough1_34kPa_3mps"
    out = tmp_path / "view.mcap"
    result = replay_offline(bag, None, defaults(), progress=False, view_mcap=out)
    assert result.view_mcap == out and out.is_file()
    with McapFile(out) as mcap:
        topics = {c.topic: c for c in mcap.channels.values()}
        assert {"/traction/state", "/traction/advice", "/roughness/profile_psd", "/roughness/iri"} <= set(topics)
        assert all(c.encoding == "json" for c in topics.values())
        states = [json.loads(bytes(data)) for chunk in mcap.chunks() for channel, _, data in mcap.messages(chunk)
                  if channel == topics["/traction/state"].id]
    assert [s["eta_n"] for s in states] == [e.eta_n for e in result.estimates]
