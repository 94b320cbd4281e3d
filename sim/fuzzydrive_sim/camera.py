"""An overhead camera as the simulator's pose source: POSE_FIX frames from the ground truth.

Every ``1 / rate_hz`` seconds the camera captures the plant's true pose (at a tick instant) with
Gaussian noise (``noise_m`` on x and y; on the heading ``noise_m / HEADING_BASE_M`` rad, as
from two markers that far apart); each frame reaches the robot ``latency`` later, drawn
uniformly from ``latency_s ± jitter_s``, and says how old it is then (``age_ms``, the time from
capture to its arrival, as a camera client that timestamps its frames would). A frame enters
the robot through the same bytes and the same link budget as the host's, at the first tick at
or after its arrival. The noise has its own random stream (seeded from the robot's seed), so
switching the camera on does not change the plant's draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fuzzydrive.protocol import DEFAULT

#: Distance between the two markers the heading is measured from [m].
HEADING_BASE_M = 0.25
#: The oldest fix the firmware takes [s] (POSE_FIX.age_ms <= 239).
MAX_AGE_S = 0.239
#: Salt of the camera's random stream (its seed is (robot seed, this)).
_STREAM = 0x706F7365


@dataclass(frozen=True)
class PoseFeedback:
    """The camera: rate [Hz], position noise [m, 1 sigma], latency and its jitter [s]."""

    rate_hz: float = 10.0
    noise_m: float = 0.005
    latency_s: float = 0.075
    jitter_s: float | None = None  # None: latency_s / 3 (75 ms -> 50..100 ms)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 0 < self.rate_hz <= 50):
            raise ValueError(f"pose feedback rate {self.rate_hz} Hz: must be in (0, 50]")
        if not (math.isfinite(self.noise_m) and 0 <= self.noise_m <= 1):
            raise ValueError(f"pose feedback noise {self.noise_m} m: must be in [0, 1]")
        j = self.jitter
        if not (math.isfinite(self.latency_s) and math.isfinite(j) and 0 <= j <= self.latency_s):
            raise ValueError(
                f"pose feedback latency {self.latency_s} s, jitter {j} s: need 0 <= jitter <= "
                "latency"
            )
        if self.latency_s + j > MAX_AGE_S:
            raise ValueError(
                f"pose feedback latency {self.latency_s} + jitter {j} s exceeds the "
                f"{MAX_AGE_S * 1000:.0f} ms the robot keeps (POSE_FIX.age_ms)"
            )

    @property
    def jitter(self) -> float:
        return self.latency_s / 3.0 if self.jitter_s is None else self.jitter_s

    def spec(self) -> str:
        """The ``rate,noise,latency[,jitter]`` text of `parse_pose_feedback`."""
        base = f"{self.rate_hz:g},{self.noise_m:g},{self.latency_s:g}"
        return base if self.jitter_s is None else f"{base},{self.jitter_s:g}"


def parse_pose_feedback(text: str) -> PoseFeedback:
    """``rate_hz,noise_m,latency_s[,jitter_s]`` (e.g. ``10,0.005,0.075``).

    Raises
    ------
    ValueError
        Not 3 or 4 numbers, or a value out of range (the message says which).
    """
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (3, 4):
        raise ValueError(
            f"pose feedback {text!r}: expected rate_hz,noise_m,latency_s[,jitter_s] "
            "(e.g. 10,0.005,0.075)"
        )
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"pose feedback {text!r}: not numbers") from None
    return PoseFeedback(vals[0], vals[1], vals[2], vals[3] if len(vals) == 4 else None)


class Camera:
    """The pose source of one simulated robot (see the module docstring).

    Parameters
    ----------
    feedback : PoseFeedback
        Rate, noise, latency.
    seed : int
        The robot's seed.
    period_ms : int
        The robot's tick period.
    """

    def __init__(self, feedback: PoseFeedback, seed: int, period_ms: int) -> None:
        self.feedback = feedback
        self.rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, _STREAM])))
        self.period_s = period_ms / 1000.0
        self._next_capture = 0.0
        self._queue: list[tuple[float, bytes]] = []  # (arrival time [s], frame), in order
        self._seq = 0
        self.sent = 0

    def capture(self, t_s: float, pose: tuple[float, float, float]) -> None:
        """At tick time ``t_s``: capture the true ``pose`` when a frame is due."""
        fb = self.feedback
        if t_s + 1e-9 < self._next_capture:
            return
        self._next_capture += 1.0 / fb.rate_hz
        x, y, th = pose
        n = self.rng.standard_normal(3)
        lat = fb.latency_s + fb.jitter * (2.0 * self.rng.random() - 1.0)
        xm = x + fb.noise_m * float(n[0])
        ym = y + fb.noise_m * float(n[1])
        thm = th + fb.noise_m / HEADING_BASE_M * float(n[2])
        b16 = (round(thm * 32768.0 / math.pi) + 32768) % 65536 - 32768
        frame = DEFAULT.encode_frame(
            "POSE_FIX",
            self._seq,
            x_mm=max(-32768, min(32767, round(xm * 1000.0))),
            y_mm=max(-32768, min(32767, round(ym * 1000.0))),
            theta_b16=b16,
            age_ms=min(round(lat * 1000.0), round(MAX_AGE_S * 1000)),
            flags=0,
        )
        self._seq = (self._seq + 1) & 0xFF
        self._queue.append((t_s + lat, frame))
        self._queue.sort(key=lambda q: q[0])

    def arrived(self, t_s: float) -> bytes:
        """The frames that have arrived by tick time ``t_s`` (their bytes, in order)."""
        out = b""
        while self._queue and self._queue[0][0] <= t_s + 1e-9:
            out += self._queue.pop(0)[1]
            self.sent += 1
        return out
