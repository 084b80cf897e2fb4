"""Inertial profiling (ASTM E950): a ranger on a moving body reads the road once the body's own
height, from an accelerometer beside it, is added back (docs/MODEL.md §10).

A downward ranger at height z_r above a datum reads r = z_r − y (y: the road). On the thesis's
rig z_r is constant, so −r is the profile; on a vehicle z_r moves with the body on its
suspension, and −r is the road minus the body's bounce. The IMU's specific force f (REP 145:
+g along z up at rest) in the world frame, minus g, is the IMU's vertical acceleration; twice
integrated it is the IMU's height z. The ranger sits at a lever arm ℓ from the IMU in the body
frame and looks along the body's −z, so with the rotation R of the IMU's orientation

    y = z + (R ℓ)_z − r (R e_z)_z.

Double integration drifts without bound (an accelerometer bias grows as t²), so, as inertial
profilers do, the profile is high-passed: a second-order Butterworth high-pass H(s) = s²/(s² +
√2 ω_c s + ω_c²) at ω_c = 2π V/λ_c, the longest wavelength λ_c a window resolves. It is applied
to both terms, the integrated one (1/s² · H = 1/(s² + √2 ω_c s + ω_c²)) and the measured one
(d = (R ℓ)_z − r (R e_z)_z), so the body's motion cancels in phase and only the road is filtered.
Each section is integrated exactly for an input linear between samples (first-order hold), so
the IMU and the ranger may run at their own rates and stamps.
"""

from __future__ import annotations

import bisect
import collections
import math
from dataclasses import dataclass

from .errors import RoughtracError, positive
from .geometry import STANDARD_GRAVITY, Quaternion, world_z
from .limits import LIMITS

ZETA = 1.0 / math.sqrt(2.0)  # Butterworth damping of the high-pass
SETTLE_TIME_CONSTANTS = 4.0  # the filter's start-up transient (the body's unknown initial speed) decays e⁻⁴ in this many 1/(ζω_c)
MIN_CUTOFF_SPEED = 0.5  # m/s: a standing vehicle keeps the cutoff of this speed, so the filter never stops forgetting
HISTORY = 64  # IMU states kept for rangers stamped between IMU samples
SPEED_SMOOTHING = 2.0  # s: the cutoff follows the speed this slowly (a jump of ω_c under a filter's state is a step in its output)
NO_ORIENTATION = -1.0  # orientation_covariance[0] of an IMU that gives no orientation (sensor_msgs/Imu)


def vertical_acceleration(force: tuple[float, float, float], q: Quaternion | None) -> float:
    """The IMU's vertical acceleration [m/s²] from its specific force [m/s²] (REP 145: +g up at rest)."""
    return world_z(q, force) - STANDARD_GRAVITY


def cutoff(speed: float, wavelength: float) -> float:
    """ω_c [rad/s] of the high-pass at ``wavelength`` [m] for a vehicle at ``speed`` [m/s]."""
    return 2.0 * math.pi * max(speed, MIN_CUTOFF_SPEED) / wavelength


def settle_time(speed: float, wavelength: float) -> float:
    """How long [s] the filter needs after a start before its heights hold the road."""
    return SETTLE_TIME_CONSTANTS / (ZETA * cutoff(speed, wavelength))


SERIES_BELOW = 0.2  # ω·h under which the input's integrals are summed as series (their closed forms cancel)


def _input_integrals(h: float, w: float, sigma: float, p12: float, p22: float) -> tuple[float, float, float, float]:
    """Γ0 = ∫₀ʰ e^{As} B ds and Γ1 = ∫₀ʰ s e^{As} B ds, B = (0, 1), as (Γ0₁, Γ0₂, Γ1₁, Γ1₂)."""
    ww = w * w
    if w * h >= SERIES_BELOW:
        g0a, g0b = (1.0 - p22 - 2.0 * sigma * p12) / ww, p12  # A⁻¹(Φ − I)B
        v0, v1 = h * p12 - g0a, h * p22 - g0b
        return g0a, g0b, (-2.0 * sigma * v0 - v1) / ww, v0  # A⁻¹(hΦB − Γ0)
    # h Σ X^k B/(k+1)! and h² Σ X^k B/(k!(k+2)) with X = Ah: each term of one sign's order, no cancellation.
    a, b = 0.0, 1.0  # X^k B
    g0a = g0b = g1a = g1b = 0.0
    fact = 1.0  # k!
    for k in range(40):
        c0, c1 = 1.0 / (fact * (k + 1)), 1.0 / (fact * (k + 2))
        g0a, g0b, g1a, g1b = g0a + c0 * a, g0b + c0 * b, g1a + c1 * a, g1b + c1 * b
        a, b = h * b, h * (-ww * a - 2.0 * sigma * b)
        fact *= k + 1
        if abs(a) + abs(b) * h < 1e-18 * fact * (abs(g0a) + abs(g0b) * h):
            break
    return h * g0a, h * g0b, h * h * g1a, h * h * g1b


def step(x1: float, x2: float, u0: float, u1: float, h: float, w: float) -> tuple[float, float]:
    """State (x, ẋ) of ẍ + 2ζω ẋ + ω² x = u after ``h`` [s], for u linear from u0 to u1: the exact
    first-order-hold solution (the 2×2 system's matrix exponential in closed form)."""
    if h <= 0.0:
        return x1, x2
    sigma, beta = ZETA * w, w * math.sqrt(1.0 - ZETA * ZETA)
    e, c, s = math.exp(-sigma * h), math.cos(beta * h), math.sin(beta * h)
    p11, p12 = e * (c + s * sigma / beta), e * s / beta
    p21, p22 = -e * s * w * w / beta, e * (c - s * sigma / beta)
    g0a, g0b, g1a, g1b = _input_integrals(h, w, sigma, p12, p22)
    slope = (u1 - u0) / h
    return (p11 * x1 + p12 * x2 + g0a * u1 - g1a * slope,
            p21 * x1 + p22 * x2 + g0b * u1 - g1b * slope)


class DirectHighPass:
    """H(s) of a measured signal d, sample by sample: d − (√2 ω s + ω²)/(s² + √2 ω s + ω²) · d."""

    def __init__(self) -> None:
        self.t: float | None = None
        self.x1 = self.x2 = self.u = self.offset = 0.0

    def reset(self) -> None:
        """Forget the past: the next sample starts the filter at rest at its value."""
        self.t = None

    def add(self, t: float, d: float, w: float) -> float:
        """H(d) at time ``t`` [s] for cutoff ``w`` [rad/s]."""
        if self.t is None:
            # At rest at the first value, taken out as a constant (H passes none): a mounting height
            # left in the state would turn every change of ω_c into a step of the output.
            self.offset, self.x1, self.x2 = d, 0.0, 0.0
        else:
            self.x1, self.x2 = step(self.x1, self.x2, self.u, d - self.offset, t - self.t, w)
        self.t, self.u = t, d - self.offset
        return self.u - (w * w * self.x1 + 2.0 * ZETA * w * self.x2)


@dataclass(frozen=True)
class ImuSetup:
    """How the IMU serves the ranger: the ranger's lever arm from the IMU in the body frame [m]
    and the cutoff wavelength λ_c [m] of the inertial profile's high-pass."""

    lever_arm: tuple[float, float, float]
    cutoff_wavelength: float

    def __post_init__(self) -> None:
        positive("inertial cutoff wavelength", self.cutoff_wavelength, "m")
        bound = LIMITS["lever arm"]
        if not all(math.isfinite(c) and bound.low <= c <= bound.high for c in self.lever_arm):
            raise RoughtracError(f"imu lever arm must be three finite lengths in {bound.describe()}, got {self.lever_arm!r}")


class InertialProfiler:
    """The IMU's filtered height, sample by sample, and the road height under the ranger at any
    ranger reading within ``max_lag`` [s] of the IMU's samples."""

    def __init__(self, setup: ImuSetup, max_lag: float) -> None:
        self.setup = setup
        self.max_lag = float(positive("imu max lag", max_lag, "s"))
        self.direct = DirectHighPass()
        self.restarts = 0
        self.heard: float | None = None  # stamp [s] of the newest sample, integrated or dropped
        self._clear()

    def _clear(self) -> None:
        self._t: list[float] = []  # IMU stamps [s], increasing
        self._state: list[tuple[float, float, float, float]] = []  # (z, ż, a, ω_c) after each sample
        self.rotation: Quaternion | None = None
        self.started: float | None = None
        self.speed = 0.0  # m/s, smoothed over SPEED_SMOOTHING: what sets ω_c
        self.offset = 0.0  # the first sample's acceleration [m/s²] (gravity's error and the bias), taken out
        self.direct.reset()

    def restart(self) -> None:
        """Start again (the IMU went silent or back in time): the filter settles anew."""
        self.restarts += 1
        self._clear()

    def drop(self, t: float) -> None:
        """A sample stamped ``t`` [s] that cannot be integrated (saturated, or an IMU that fails its
        checks): the filter forgets its state and starts again at the next sample it is given."""
        if self._t:
            self.restart()
        self.heard = t

    def listening(self, t: float) -> bool:
        """Whether the IMU was heard within max_lag of ``t`` [s], integrated or not: a filter
        restarting after a dropped sample, not an IMU gone."""
        return self.heard is not None and abs(t - self.heard) <= self.max_lag

    def on_imu(self, t: float, accel: float, rotation: Quaternion | None, speed: float) -> None:
        """One IMU sample: stamp [s], vertical acceleration [m/s²], orientation, speed [m/s]."""
        if not math.isfinite(accel):
            raise RoughtracError(f"imu vertical acceleration {accel!r} is not finite")
        self.heard = t
        if self._t and (t <= self._t[-1] or t - self._t[-1] > self.max_lag):
            if t == self._t[-1]:
                return  # a repeated stamp adds nothing
            self.restart()
        if self._t:
            self.speed += (speed - self.speed) * min(1.0, (t - self._t[-1]) / SPEED_SMOOTHING)
            w = self.cutoff
            z, zd, a, _ = self._state[-1]
            z, zd = step(z, zd, a, accel - self.offset, t - self._t[-1], w)  # the 1/(s² + √2ω s + ω²) section
        else:
            self.speed, self.offset = speed, accel
            w = self.cutoff
            z = zd = 0.0
            self.started = t
        accel -= self.offset
        self._t.append(t)
        self._state.append((z, zd, accel, w))
        if len(self._t) > HISTORY:
            del self._t[0], self._state[0]
        self.rotation = rotation

    @property
    def cutoff(self) -> float:
        """ω_c [rad/s] now."""
        return cutoff(self.speed, self.setup.cutoff_wavelength)

    def settled(self, t: float) -> bool:
        """Whether the filter has run long enough by ``t`` [s] to hold the road (not its start)."""
        return self.started is not None and t - self.started >= settle_time(self.speed, self.setup.cutoff_wavelength)

    def fresh(self, t: float) -> bool:
        """Whether an IMU sample lies within max_lag of ``t`` [s] (before or after)."""
        return bool(self._t) and self._t[0] - self.max_lag <= t <= self._t[-1] + self.max_lag

    def body_height(self, t: float) -> float:
        """H(z) of the IMU [m] at ``t`` [s]: propagated from the sample before it (input linear to the
        next sample, or held after the last)."""
        if not self.fresh(t):
            raise RoughtracError(f"no IMU sample within {self.max_lag:g} s of t = {t:.3f} s")
        i = bisect.bisect_right(self._t, t) - 1
        if i < 0:
            i = 0  # before the oldest kept sample (within max_lag): back from it, input held
        z, zd, a, w = self._state[i]
        u1 = a
        if i + 1 < len(self._t):
            a_next = self._state[i + 1][2]
            u1 = a + (a_next - a) * (t - self._t[i]) / (self._t[i + 1] - self._t[i])
        if t < self._t[i]:
            return z + zd * (t - self._t[i])
        return step(z, zd, a, u1, t - self._t[i], w)[0]

    def height(self, t: float, range_: float) -> float:
        """The road's height [m] under the ranger reading ``range_`` [m] at ``t`` [s], high-passed."""
        q = self.rotation
        lever = world_z(q, self.setup.lever_arm)
        d = lever - range_ * world_z(q, (0.0, 0.0, 1.0))  # the beam along the body's −z
        return self.body_height(t) + self.direct.add(t, d, self.cutoff)


GRAVITY_SPAN = 2.0  # s of samples over which the IMU's mean vertical specific force must be g
GRAVITY_TOLERANCE = 0.15 * STANDARD_GRAVITY  # m/s²: a body's bounce averages to far less over GRAVITY_SPAN; a 90° error is g
CHECK_MIN_SPAN = 0.5  # s: an IMU heard for less is not yet judged (its filter settles longer anyway below 36 m/s)
STUCK_SPAN = 1.0  # s: an accelerometer on a vehicle whose three axes repeat one value this long is stuck
STUCK_SAMPLES = 20  # and over at least this many samples
RATE_SPAN = 100  # distinct stamps over which the rate is measured


class ImuCheck:
    """Whether an IMU can be believed, from its own samples: its orientation and accelerometer must
    agree on gravity (the mean of (R f)_z over GRAVITY_SPAN is g), its accelerometer must move, and
    it must sample the body at least at ``min_rate`` [Hz], its rate from distinct stamps only."""

    def __init__(self, min_rate: float) -> None:
        self.min_rate = float(min_rate)
        self.repeated = 0  # samples whose stamp repeated the one before: not samples of the body
        self._reset()

    def _reset(self) -> None:
        self.stamps: collections.deque[float] = collections.deque(maxlen=RATE_SPAN)  # distinct, increasing
        self._times: collections.deque[float] = collections.deque()
        self._accel: collections.deque[float] = collections.deque()  # (R f)_z − g of each sample
        self._last_force: tuple[float, float, float] | None = None
        self._same_since = 0.0  # stamp from which the force has not changed
        self._same = 0
        self.fault = ""  # why the IMU cannot be believed now ('' when it can, or is not yet judged)

    def see(self, t: float, force: tuple[float, float, float] | None, accel: float) -> bool:
        """One sample stamped ``t`` [s]: its specific force [m/s²] (None when saturated: its stamp
        counts, its value does not) and its vertical acceleration [m/s²]. False for a repeated stamp."""
        if self.stamps and t == self.stamps[-1]:
            self.repeated += 1
            return False
        if self.stamps and t < self.stamps[-1]:
            self._reset()  # back in time: judged anew
        self.stamps.append(t)
        if force is not None:
            self._times.append(t)
            self._accel.append(accel)
            while self._times[0] < t - GRAVITY_SPAN:
                self._times.popleft()
                self._accel.popleft()
            if force == self._last_force:
                self._same += 1
            else:
                self._last_force, self._same_since, self._same = force, t, 1
        self.fault = self._judge()
        return True

    @property
    def rate(self) -> float:
        """Samples per second [Hz]: the inverse of the median spacing of the recent distinct stamps
        (0 before two), so a gap or jitter does not move it."""
        if len(self.stamps) < 2:
            return 0.0
        spacing = sorted(b - a for a, b in zip(list(self.stamps), list(self.stamps)[1:]))
        return 1.0 / spacing[len(spacing) // 2]

    def judged(self) -> bool:
        """Whether samples over CHECK_MIN_SPAN came to judge the IMU by."""
        return len(self._times) >= 3 and self._times[-1] - self._times[0] >= CHECK_MIN_SPAN

    def _judge(self) -> str:
        if self._same >= STUCK_SAMPLES and self.stamps[-1] - self._same_since >= STUCK_SPAN:
            f = self._last_force or (0.0, 0.0, 0.0)
            what = "dead (it reads zero)" if not any(f) else f"stuck at ({f[0]:g}, {f[1]:g}, {f[2]:g}) m/s²"
            return f"the imu's accelerometer is {what} over {self._same} samples"
        if self.judged():
            mean = sum(self._accel) / len(self._accel)
            if not abs(mean) <= GRAVITY_TOLERANCE:
                return (f"the imu contradicts itself: with its orientation its accelerometer puts "
                        f"{(mean + STANDARD_GRAVITY) / STANDARD_GRAVITY:.2f} g up over {self._times[-1] - self._times[0]:.1f} s, "
                        "not the 1 g of gravity")
        if len(self.stamps) >= 3 and self.rate < self.min_rate:
            repeats = f" ({self.repeated} repeated stamps not counted)" if self.repeated else ""
            return (f"the imu samples at {self.rate:.3g} Hz{repeats}, below the {self.min_rate:g} Hz (twice band_high) "
                    "its height needs to follow the body")
        return ""
