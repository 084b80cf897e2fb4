"""Test hosts in Linux network namespaces: two namespaces joined by a veth pair, or by a third
that bridges them in user space and drops and delays frames one way (this kernel has no netem).

Run as a script, it is that bridge:  python netns_helpers.py bridge IF_A IF_B --loss 0.2 --delay 0.02
"""

from __future__ import annotations

import argparse
import heapq
import os
import random
import select
import shutil
import socket
import subprocess
import time
import uuid
from dataclasses import dataclass, field

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4
MTU = 65000  # one DDS datagram per Ethernet frame: a dropped frame is a dropped datagram, not a fragment


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


def namespaces_unavailable() -> str:
    """Why network namespaces cannot be used here ('' when they can)."""
    if shutil.which("ip") is None:
        return "iproute2 ('ip') is not installed"
    if os.geteuid() != 0:
        return "creating network namespaces needs root"
    probe = f"rtprobe{uuid.uuid4().hex[:6]}"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"'ip netns add' is not permitted here: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return ""


@dataclass
class Hosts:
    """Namespaces ``a`` and ``b`` on one subnet (a: .1, b: .2), directly or through a bridge namespace."""

    bridged: bool = False
    tag: str = field(default_factory=lambda: uuid.uuid4().hex[:6])
    names: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.a, self.b, self.c = f"rta{self.tag}", f"rtb{self.tag}", f"rtc{self.tag}"
        subnet = 10 + int(self.tag[:2], 16) % 200
        self.addr_a, self.addr_b = f"10.{subnet}.7.1", f"10.{subnet}.7.2"
        try:
            self._make()
        except BaseException:
            self.close()
            raise

    def _make(self) -> None:
        for ns in (self.a, self.b) + ((self.c,) if self.bridged else ()):
            _ip("netns", "add", ns)
            self.names.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        ends = []
        if self.bridged:
            _ip("link", "add", f"va{self.tag}", "netns", self.a, "type", "veth", "peer", "name", f"ca{self.tag}", "netns", self.c)
            _ip("link", "add", f"vb{self.tag}", "netns", self.b, "type", "veth", "peer", "name", f"cb{self.tag}", "netns", self.c)
            for dev in (f"ca{self.tag}", f"cb{self.tag}"):
                _ip("-n", self.c, "link", "set", dev, "mtu", str(MTU), "promisc", "on", "up")
            ends = [(self.a, f"va{self.tag}", self.addr_a), (self.b, f"vb{self.tag}", self.addr_b)]
        else:
            _ip("link", "add", f"va{self.tag}", "netns", self.a, "type", "veth", "peer", "name", f"vb{self.tag}", "netns", self.b)
            ends = [(self.a, f"va{self.tag}", self.addr_a), (self.b, f"vb{self.tag}", self.addr_b)]
        for ns, dev, addr in ends:
            _ip("-n", ns, "link", "set", dev, "mtu", str(MTU), "up")
            _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)  # DDS discovery is multicast

    def run(self, ns: str, argv: list[str], env: dict[str, str], **kwargs: object) -> subprocess.Popen[str]:
        """Start ``argv`` inside namespace ``ns``."""
        return subprocess.Popen(["ip", "netns", "exec", ns, *argv], env=env, text=True, **kwargs)  # type: ignore[call-overload]

    def bridge(self, loss: float, delay: float, env: dict[str, str], seed: int = 1,
               outage: tuple[float, float] | None = None) -> subprocess.Popen[str]:
        """Start the user-space bridge in ``c``: a→b frames dropped with probability ``loss`` and
        held ``delay`` s; with ``outage`` (start, length) [s], every a→b frame dropped for that long."""
        argv = ["python3", os.path.abspath(__file__), "bridge", f"ca{self.tag}", f"cb{self.tag}",
                "--loss", str(loss), "--delay", str(delay), "--seed", str(seed)]
        if outage is not None:
            argv += ["--outage", str(outage[0]), str(outage[1])]
        return self.run(self.c, argv, env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)

    def close(self) -> None:
        """Delete the namespaces (and with them their interfaces)."""
        for ns in self.names:
            _ip("netns", "del", ns, check=False)
        self.names.clear()


def without_udp_checksum(frame: bytes) -> bytes:
    """An IPv4/UDP frame with its UDP checksum zeroed ('none', valid over IPv4). A veth leaves the
    checksum to be completed by the receiving stack; re-sent from a raw socket it would be wrong."""
    if len(frame) < 34 or frame[12:14] != b"\x08\x00" or frame[23] != 17:
        return frame
    at = 14 + (frame[14] & 0x0F) * 4 + 6
    return frame[:at] + b"\x00\x00" + frame[at + 2:]


def bridge(a: str, b: str, loss: float, delay: float, seed: int, outage: tuple[float, float] | None) -> None:
    """Forward Ethernet frames between interfaces ``a`` and ``b`` until killed."""
    rng = random.Random(seed)
    socks = {}
    for name in (a, b):
        s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 24)
        s.bind((name, 0))
        socks[name] = s
    other = {socks[a]: socks[b], socks[b]: socks[a]}
    pending: list[tuple[float, int, bytes]] = []  # (due time, order, frame) bound for b
    order = 0
    start = time.monotonic()
    while True:
        timeout = max(0.0, pending[0][0] - time.monotonic()) if pending else 0.5
        ready, _, _ = select.select(list(other), [], [], timeout)
        for s in ready:
            frame, addr = s.recvfrom(1 << 17)
            if addr[2] == PACKET_OUTGOING:
                continue  # our own send, seen on the way out
            frame = without_udp_checksum(frame)
            if s is socks[a]:
                now = time.monotonic()
                down = outage is not None and outage[0] <= now - start < outage[0] + outage[1]
                if down or rng.random() < loss:
                    continue
                heapq.heappush(pending, (now + delay, order, frame))
                order += 1
            else:
                socks[a].send(frame)
        now = time.monotonic()
        while pending and pending[0][0] <= now:
            socks[b].send(heapq.heappop(pending)[2])


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("mode", choices=["bridge"])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--loss", type=float, default=0.0)
    parser.add_argument("--delay", type=float, default=0.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--outage", type=float, nargs=2, default=None)
    args = parser.parse_args()
    bridge(args.a, args.b, args.loss, args.delay, args.seed, tuple(args.outage) if args.outage else None)
