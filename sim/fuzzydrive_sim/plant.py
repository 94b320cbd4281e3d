"""Plant model of the simulated robot: motors, driver, wheels, slip, encoders, true pose.

The model (equations in docs/simulator.md):

* **Driver.** Signed 8-bit duty ``d`` (saturated to +-255) gives the averaged armature voltage
  ``V = sgn(d) (|d|/255) (V_s - V_drop)`` when ``|d| >= deadband_duty``, else 0. The PWM carrier
  (490-980 Hz on the Uno) is far faster than the motor, so the average is what matters.
* **Motor + gearbox + reflected robot inertia**, first order with back-EMF and friction, per
  side ``i``::

      tau domega/dt = K_i (V + n_i - V_c sgn(omega)) - omega          (moving)
      omega = 0 while |V + n_i| <= V_st                                (stuck, static friction)

  with ``K_i = g_i omega_nl / (V_rated - V_c)`` so that the nominal motor reaches its no-load
  speed at its rated voltage; ``g_i`` is the per-motor gain mismatch and ``n_i`` a load-torque
  noise (as an equivalent voltage, held for one control tick). Within a control tick the input
  is constant, so the response is solved in closed form (exponential segments, with the exact
  instant where the wheel stops or reverses), not integrated numerically.
* **Wheels.** Travel per substep ``ds_i = r_i (1 - s_i) dphi_i`` with the *true* radii
  ``r_i = (D/2)(1 + eps_i)`` and a random longitudinal slip ``s_i`` (Ornstein-Uhlenbeck).
* **Kinematics**, exact arc per physics substep (>= 1 kHz) on the true wheelbase
  ``b (1 + eps_b)``, plus a lateral skid ``v_lat = -k_lat v omega + noise`` (outward in a turn).
* **Traction** (friction circle): the tyre forces the wheels' accelerations and the centripetal
  acceleration demand, per drive wheel, against ``mu N`` (``N`` its share of the weight); beyond
  it the wheel slips: the ground transmits only ``mu N`` and the robot's true motion lags the
  wheels' (the encoders still count the wheels). See :class:`TractionParams`.
* **Encoders**, quadrature, ``ppr x decoding`` counts per wheel revolution with a random initial
  phase: ``count = floor(phi/(2 pi) cpr + p0) - floor(p0)``.

The true pose never leaves this module except as ground truth: the controller sees encoder
counts only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Final

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

TWO_PI: Final = 2.0 * math.pi

#: Voltage drop of each driver type [V] (both switches of the bridge, at a small motor's current).
DRIVER_DROP_V: Final[dict[str, float]] = {
    "ideal": 0.0,
    "l298n": 2.0,  # bipolar H-bridge: V_CEsat(high) + V_CEsat(low), ~1.8-2.5 V at 0.3-1 A
    "tb6612": 0.3,  # MOSFET H-bridge: ~0.5 ohm total at ~0.5 A
}


@dataclass(frozen=True)
class MotorParams:
    """DC gear motor (output shaft), shared by both sides except the per-side gains.

    Attributes
    ----------
    rated_voltage_v : float
        Voltage at which ``no_load_rpm`` is specified [V] (paper: 12 V).
    no_load_rpm : float
        Output-shaft speed at rated voltage without load [rev/min] (paper: 350 RPM).
    tau_s : float
        Mechanical time constant with the robot's inertia reflected to the shaft [s].
    coulomb_v : float
        Kinetic (Coulomb) friction as an equivalent armature voltage [V].
    static_v : float
        Breakaway voltage: a stopped wheel stays stopped while ``|V| <= static_v`` [V].
    gain_left, gain_right : float
        Per-motor gain factors (mismatch), 1 = nominal [-].
    noise_v : float
        Standard deviation of the load-torque noise, as voltage, new each tick [V].
    """

    rated_voltage_v: float = 12.0
    no_load_rpm: float = 350.0
    tau_s: float = 0.06
    coulomb_v: float = 1.0
    static_v: float = 1.2
    gain_left: float = 1.0
    gain_right: float = 1.0
    noise_v: float = 0.0


@dataclass(frozen=True)
class DriverParams:
    """Motor driver (H-bridge) fed by the 8-bit PWM duty.

    Attributes
    ----------
    type : str
        ``"ideal"``, ``"l298n"`` or ``"tb6612"``; selects the default ``drop_v``.
    supply_v : float
        Motor supply voltage [V].
    drop_v : float or None
        Bridge voltage drop [V]; None = the type's default (``DRIVER_DROP_V``).
    deadband_duty : int
        Duties with ``|d|`` below this give no output (driver threshold) [duty/255].
    """

    type: str = "l298n"
    supply_v: float = 12.0
    drop_v: float | None = None
    deadband_duty: int = 0

    @property
    def effective_drop_v(self) -> float:
        """Voltage drop in use [V]."""
        return DRIVER_DROP_V[self.type] if self.drop_v is None else self.drop_v


@dataclass(frozen=True)
class WheelParams:
    """Wheels and their systematic (odometry) errors.

    Attributes
    ----------
    diameter_mm : float
        Nominal wheel diameter [mm] (paper: 85 mm).
    wheelbase_mm : float
        Nominal wheelbase, contact to contact [mm] (paper: 250 mm).
    diameter_error_left, diameter_error_right : float
        True diameter = nominal x (1 + error) [-].
    wheelbase_error : float
        True wheelbase = nominal x (1 + error) [-].
    """

    diameter_mm: float = 85.0
    wheelbase_mm: float = 250.0
    diameter_error_left: float = 0.0
    diameter_error_right: float = 0.0
    wheelbase_error: float = 0.0


@dataclass(frozen=True)
class EncoderParams:
    """Quadrature encoders on the wheel shafts.

    Attributes
    ----------
    ppr : int
        Pulses (lines) per wheel revolution (paper: 360 PPR).
    decoding : int
        Counts per pulse: 1, 2 or 4 (x1/x2/x4 decoding). The firmware counts ``encoder_cpr``
        = 360 counts per revolution (0.742 mm per count), i.e. x1.
    random_phase : bool
        Start each encoder at a random fraction of a count (else exactly on an edge).
    """

    ppr: int = 360
    decoding: int = 1
    random_phase: bool = True

    @property
    def counts_per_rev(self) -> int:
        """Counts per wheel revolution [count/rev]."""
        return self.ppr * self.decoding


@dataclass(frozen=True)
class SlipParams:
    """Random wheel-ground slip.

    Attributes
    ----------
    longitudinal_mean : float
        Mean fraction of wheel travel lost [-].
    longitudinal_std : float
        Standard deviation of the slip fraction, per wheel [-].
    correlation_s : float
        Correlation time of the slip and lateral-noise processes [s].
    lateral_gain_s : float
        Lateral skid speed per centripetal acceleration, ``v_lat = -k v omega`` [s].
    lateral_noise_mm_s : float
        Standard deviation of a random lateral velocity [mm/s].
    """

    longitudinal_mean: float = 0.0
    longitudinal_std: float = 0.0
    correlation_s: float = 0.5
    lateral_gain_s: float = 0.0
    lateral_noise_mm_s: float = 0.0


#: Standard gravity [m/s^2].
G_M_S2: Final = 9.80665


@dataclass(frozen=True)
class TractionParams:
    """Tyre-ground friction: how much force the drive wheels can transmit (friction circle).

    Each drive wheel carries ``N = drive_weight_fraction m g / 2`` and transmits at most
    ``mu N`` in any direction: its longitudinal force (linear and yaw acceleration of the body)
    and its lateral force (centripetal acceleration ``v omega``) together. Beyond that the
    wheel slips.

    Attributes
    ----------
    enabled : bool
        Apply the limit. Off by default (perfect grip): the bring-up tools' simulated
        measurements drive full-duty steps on a robot that is meant to stand with its wheels
        lifted; `fuzzydrive experiment` (and a tuner) turn it on for every run
        (``traction.enabled=true``).
    mu : float
        Tyre-floor friction coefficient [-] (rubber on a hard indoor floor: 0.5-0.8).
    mass_kg : float
        Robot mass [kg].
    drive_weight_fraction : float
        Fraction of the weight on the two drive wheels (the rest on the caster) [-].
    yaw_inertia_kg_m2 : float
        Moment of inertia about the vertical axis through the wheel axle's centre [kg m^2].
    """

    enabled: bool = False
    mu: float = 0.6
    mass_kg: float = 1.5
    drive_weight_fraction: float = 0.8
    yaw_inertia_kg_m2: float = 0.017

    @property
    def wheel_force_max_n(self) -> float:
        """Largest force one drive wheel transmits, ``mu N`` [N]."""
        return self.mu * self.drive_weight_fraction * self.mass_kg * G_M_S2 / 2.0


@dataclass(frozen=True)
class WiringParams:
    """How the motors and encoders are connected: all False is a correctly wired robot.

    Each flag is a wiring mistake a new robot can have, for `fuzzydrive check` to find.

    Attributes
    ----------
    motors_swapped : bool
        The firmware's left motor output drives the right motor, and the other way round.
    motor_left_reversed, motor_right_reversed : bool
        That motor's leads are swapped: a forward duty turns the wheel backwards.
    encoders_swapped : bool
        The left wheel's encoder is wired to the firmware's right encoder input, and vice versa.
    encoder_left_reversed, encoder_right_reversed : bool
        That encoder's A and B are swapped: forward travel counts down.
    encoder_left_dead, encoder_right_dead : bool
        That encoder gives no counts (unplugged, no supply).
    """

    motors_swapped: bool = False
    motor_left_reversed: bool = False
    motor_right_reversed: bool = False
    encoders_swapped: bool = False
    encoder_left_reversed: bool = False
    encoder_right_reversed: bool = False
    encoder_left_dead: bool = False
    encoder_right_dead: bool = False


@dataclass(frozen=True)
class SimParams:
    """Simulation rates and the serial link.

    Attributes
    ----------
    physics_hz : int
        Physics substep rate [Hz]; a multiple of ``loop_hz``, >= 1000.
    loop_hz : int
        Control loop rate [Hz]; must equal the firmware's (50 Hz).
    baud : int
        UART speed [bit/s]: per tick the core may send at most ``baud / 10 / loop_hz`` bytes
        (8N1); its TX ring drops (and counts) what does not fit, as on the robot. 0 = unlimited.
    ground_truth : bool
        Publish SIM_GROUND_TRUTH frames after each tick's telemetry.
    """

    physics_hz: int = 1000
    loop_hz: int = 50
    baud: int = 115200
    ground_truth: bool = True


@dataclass(frozen=True)
class RobotParams:
    """Every parameter of the simulated robot (defaults: the paper's Table 2 robot)."""

    name: str = "paper-table2"
    motor: MotorParams = field(default_factory=MotorParams)
    driver: DriverParams = field(default_factory=DriverParams)
    wheels: WheelParams = field(default_factory=WheelParams)
    encoder: EncoderParams = field(default_factory=EncoderParams)
    slip: SlipParams = field(default_factory=SlipParams)
    traction: TractionParams = field(default_factory=TractionParams)
    wiring: WiringParams = field(default_factory=WiringParams)
    sim: SimParams = field(default_factory=SimParams)

    def with_updates(self, updates: dict[str, dict[str, Any]]) -> RobotParams:
        """A copy with ``{section: {key: value}}`` replaced (no validation here)."""
        kw: dict[str, Any] = {}
        for section, vals in updates.items():
            kw[section] = replace(getattr(self, section), **vals)
        return replace(self, **kw)

    def as_dict(self) -> dict[str, Any]:
        """``{section: {key: value}}`` plus ``name``."""
        out: dict[str, Any] = {"name": self.name}
        for f in fields(self):
            if f.name != "name":
                sec = getattr(self, f.name)
                out[f.name] = {g.name: getattr(sec, g.name) for g in fields(sec)}
        return out


#: Disturbance presets: section/key overrides applied over the robot file. Every preset sets
#: every disturbance key, so presets never combine with the file's own disturbance values.
DISTURBANCE_KEYS: Final[dict[str, tuple[str, ...]]] = {
    "motor": ("gain_left", "gain_right", "noise_v"),
    "wheels": ("diameter_error_left", "diameter_error_right", "wheelbase_error"),
    "slip": ("longitudinal_mean", "longitudinal_std", "lateral_gain_s", "lateral_noise_mm_s"),
}

_ZERO: Final[dict[str, dict[str, Any]]] = {
    "motor": {"gain_left": 1.0, "gain_right": 1.0, "noise_v": 0.0},
    "wheels": {"diameter_error_left": 0.0, "diameter_error_right": 0.0, "wheelbase_error": 0.0},
    "slip": {
        "longitudinal_mean": 0.0,
        "longitudinal_std": 0.0,
        "lateral_gain_s": 0.0,
        "lateral_noise_mm_s": 0.0,
    },
}


def _preset(**over: dict[str, Any]) -> dict[str, dict[str, Any]]:
    out = {k: dict(v) for k, v in _ZERO.items()}
    for sec, vals in over.items():
        out[sec].update(vals)
    return out


_SLIP: Final = {
    "longitudinal_mean": 0.01,
    "longitudinal_std": 0.01,
    "lateral_gain_s": 0.05,
    "lateral_noise_mm_s": 2.0,
}
_ODOBIAS: Final = {
    "diameter_error_left": 0.005,
    "diameter_error_right": -0.005,
    "wheelbase_error": 0.02,
}

#: name -> (description, overrides).
PRESETS: Final[dict[str, tuple[str, dict[str, dict[str, Any]]]]] = {
    "nominal": (
        "ideal geometry, matched motors, no slip, no noise (quantisation and friction remain)",
        _preset(),
    ),
    "slip": (
        "random longitudinal slip 1 % +- 1 % per wheel (0.5 s correlation), lateral skid "
        "0.05 s x centripetal acceleration, 2 mm/s lateral noise",
        _preset(slip=_SLIP),
    ),
    "odobias": (
        "systematic odometry errors: left wheel +0.5 %, right -0.5 % diameter (1 % difference), "
        "wheelbase +2 %",
        _preset(wheels=_ODOBIAS),
    ),
    "all": (
        "slip + odobias + motor gains 1.03 / 0.97 + 0.1 V load-torque noise",
        _preset(
            slip=_SLIP,
            wheels=_ODOBIAS,
            motor={"gain_left": 1.03, "gain_right": 0.97, "noise_v": 0.1},
        ),
    ),
}


def apply_disturbance(params: RobotParams, name: str | None) -> RobotParams:
    """Apply a named disturbance preset (None: keep the robot file's values).

    Raises
    ------
    ValueError
        Unknown preset (the message lists the known ones).
    """
    if name is None:
        return params
    if name not in PRESETS:
        raise ValueError(f"unknown disturbance {name!r}; known: {', '.join(PRESETS)}")
    return params.with_updates(PRESETS[name][1])


#: Ticks of random numbers drawn at a time.
_NOISE_BLOCK: Final = 256


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (a + math.pi) % TWO_PI - math.pi


class Plant:
    """The robot's physics, advanced one control tick at a time.

    Parameters
    ----------
    params : RobotParams
        The robot (validated by the loader; the constructor checks only what it relies on).
    rng : numpy.random.Generator
        Source of every random number (initial encoder phases, noise, slip). The number of
        draws per tick is fixed, so a seed gives the same run whatever the parameters.

    Attributes
    ----------
    x_m, y_m, theta_rad : float
        True pose [m, m, rad] (theta unwrapped).
    omega : numpy.ndarray
        True wheel speeds (left, right) [rad/s].
    phi : numpy.ndarray
        True wheel angles (left, right) [rad].
    t_s : float
        Simulated time [s].
    """

    def __init__(self, params: RobotParams, rng: np.random.Generator) -> None:
        self.p = params
        self.rng = rng
        sp = params.sim
        if sp.physics_hz % sp.loop_hz:
            raise ValueError("sim.physics_hz must be a multiple of sim.loop_hz")
        self.n_sub = sp.physics_hz // sp.loop_hz
        self.tick_s = 1.0 / sp.loop_hz
        self.h_s = self.tick_s / self.n_sub
        m = params.motor
        w_nl = m.no_load_rpm * TWO_PI / 60.0
        k = w_nl / (m.rated_voltage_v - m.coulomb_v)
        self.k_rad_s_v = (k * m.gain_left, k * m.gain_right)
        self.tau = m.tau_s
        dr = params.driver
        self.v_full = dr.supply_v - dr.effective_drop_v
        w = params.wheels
        self.r_m = (
            w.diameter_mm / 2000.0 * (1.0 + w.diameter_error_left),
            w.diameter_mm / 2000.0 * (1.0 + w.diameter_error_right),
        )
        self.b_m = w.wheelbase_mm / 1000.0 * (1.0 + w.wheelbase_error)
        self.cpr = params.encoder.counts_per_rev
        # substep end times within a tick and their exponentials (tau is the same both sides)
        self._t = self.h_s * np.arange(1, self.n_sub + 1, dtype=np.float64)
        self._one_minus_e = -np.expm1(-self._t / self.tau)
        self._e = 1.0 - self._one_minus_e
        self._d_ome = np.diff(self._one_minus_e, prepend=0.0)
        self._d_max = float(self._d_ome.max())
        self._e_end = float(self._e[-1])
        d = self._d_ome
        t_mid = self._t - 0.5 * self.h_s
        ome_mid = self._one_minus_e - 0.5 * d
        # basis of the fast path (see advance): 1, d, d^2, d^3, t_mid, (1 - e)_mid
        self._basis = np.column_stack([np.ones_like(d), d, d * d, d * d * d, t_mid, ome_mid])
        self._loop_basis: list[tuple[float, float, float]] | None = (
            list(zip(d.tolist(), t_mid.tolist(), ome_mid.tolist(), strict=True))
            if self.n_sub <= 40
            else None
        )
        self._force_general = False  # tests: always take the general (array) path
        # state
        self.t_s = 0.0
        self.x_m = 0.0
        self.y_m = 0.0
        self.theta_rad = 0.0
        self.omega = np.zeros(2)
        self.phi = np.zeros(2)
        ph = rng.random(2)
        self.enc_phase = ph if params.encoder.random_phase else np.zeros(2)
        self.slip = np.full(2, params.slip.longitudinal_mean)
        self.v_lat_noise = 0.0
        sl = params.slip
        self._ou_a = math.exp(-self.tick_s / sl.correlation_s) if sl.correlation_s > 0 else 0.0
        self._ou_b = math.sqrt(1.0 - self._ou_a**2)
        self.voltage = np.zeros(2)
        # traction: ground speed of each wheel's contact point [m/s] (lags the wheel's while it
        # slips), the body's lateral sliding speed [m/s, +left] and how many ticks slipped
        self.ground_speed = [0.0, 0.0]
        self.slide_speed = 0.0
        self.traction_slipping = False
        self.slip_ticks = 0
        self._lagging = False  # the contact speeds differ from the wheels' (a slip since)
        self._noise: list[list[float]] = []
        #: Set True to keep each tick's wheel angles at the substep ends (`substep_phi`): the
        #: processor-in-the-loop bridge turns them into encoder edges. Off for the SIL's speed.
        self.record_substeps = False
        #: Wheel angles since the start of the last tick at each substep end [rad], shape
        #: (2, n_sub); None unless `record_substeps`.
        self.substep_phi: FloatArray | None = None

    # ---- inputs / outputs ----
    def duty_to_voltage(self, duty: int) -> float:
        """Averaged armature voltage for a signed duty [V] (saturated to +-255)."""
        d = max(-255, min(255, int(duty)))
        if abs(d) < self.p.driver.deadband_duty or d == 0:
            return 0.0
        return d / 255.0 * self.v_full

    def encoder_counts(self) -> tuple[int, int]:
        """Cumulative counts at the firmware's (left, right) encoder inputs now [count]: the
        wheels' encoders through the robot's wiring (`WiringParams`)."""
        k = self.cpr / TWO_PI
        ph = self.enc_phase
        w = self.p.wiring
        left = 0 if w.encoder_left_dead else math.floor(float(self.phi[0]) * k + float(ph[0]))
        right = 0 if w.encoder_right_dead else math.floor(float(self.phi[1]) * k + float(ph[1]))
        left = -left if w.encoder_left_reversed else left
        right = -right if w.encoder_right_reversed else right
        return (right, left) if w.encoders_swapped else (left, right)

    def wired_duties(self, pwm_left: int, pwm_right: int) -> tuple[int, int]:
        """The duties (left motor, right motor) the firmware's outputs put on the motors."""
        w = self.p.wiring
        if w.motors_swapped:
            pwm_left, pwm_right = pwm_right, pwm_left
        return (
            -pwm_left if w.motor_left_reversed else pwm_left,
            -pwm_right if w.motor_right_reversed else pwm_right,
        )

    def quadrature_edges(self, phi: FloatArray, side: int) -> npt.NDArray[np.int64]:
        """Quadrature edge index of wheel ``side`` at wheel angles ``phi`` [rad].

        Both channels' edges: ``4 ppr`` per revolution, ``E = floor(phi 4 ppr / 2 pi + 4 p /
        decoding)``, so that ``floor(E decoding / 4)`` is :meth:`encoder_counts`' count: a
        decoder that counts every edge from ``E = 0`` at power-up and reports ``E`` shifted
        right by ``2 - log2(decoding)`` (the Uno firmware: x4, shift 2 for ``decoding = 1``)
        reads the same count, provided it first receives ``E(0)`` edges (0 to 3).
        """
        e = self.p.encoder
        k = 4.0 * e.ppr / TWO_PI
        off = 4.0 * float(self.enc_phase[side]) / e.decoding
        return np.floor(phi * k + off).astype(np.int64)

    def pose(self) -> tuple[float, float, float]:
        """True pose (x [m], y [m], theta [rad] wrapped to [-pi, pi))."""
        return self.x_m, self.y_m, wrap_angle(self.theta_rad)

    # ---- dynamics ----
    def _segments(self, i: int, v: float) -> tuple[float, float] | None:
        """Coefficients ``(ss, w0 - ss)`` when motor ``i`` keeps one regime over the tick.

        Then ``omega(t) = ss + (w0 - ss) exp(-t/tau)``. None when the wheel stops or reverses
        within the tick (see :meth:`_motor_general`). A stuck wheel gives ``(0, 0)``.
        """
        m = self.p.motor
        w0 = float(self.omega[i])
        if w0 == 0.0:
            if abs(v) <= m.static_v:
                return 0.0, 0.0
            s = 1.0 if v > 0 else -1.0
            ss = self.k_rad_s_v[i] * (v - m.coulomb_v * s)
            return ss, -ss  # starts from rest
        s = 1.0 if w0 > 0 else -1.0
        ss = self.k_rad_s_v[i] * (v - m.coulomb_v * s)
        if ss * s > 0.0 or ss == 0.0:
            return ss, w0 - ss
        # decelerating through zero: crosses at t* = tau ln(1 - w0/ss)
        if self.tau * math.log1p(-w0 / ss) >= self.tick_s:
            return ss, w0 - ss
        return None

    def _motor_general(self, i: int, v: float) -> FloatArray:
        """Wheel angle since the tick start at each substep end [rad], through a stop/reversal.

        Exact: exponential segment to the zero crossing at ``t*``, then stuck (static
        friction holds) or a new exponential segment from rest in the other direction.
        """
        m = self.p.motor
        k = self.k_rad_s_v[i]
        tau = self.tau
        w0 = float(self.omega[i])
        t = self._t
        s = 1.0 if w0 > 0 else -1.0
        ss = k * (v - m.coulomb_v * s)
        t_star = tau * math.log1p(-w0 / ss)
        phi_star = ss * t_star + (w0 - ss) * tau * (-math.expm1(-t_star / tau))
        before = t <= t_star
        phi = np.where(before, ss * t + (w0 - ss) * tau * self._one_minus_e, phi_star)
        if abs(v) <= m.static_v:  # static friction holds it
            self.omega[i] = 0.0
            return phi
        s2 = 1.0 if v > 0 else -1.0
        ss2 = k * (v - m.coulomb_v * s2)
        u = np.maximum(t - t_star, 0.0)
        om = -np.expm1(-u / tau)
        self.omega[i] = ss2 * float(om[-1])
        return np.where(before, phi, phi_star + ss2 * u - ss2 * tau * om)

    def advance(self, pwm_left: int, pwm_right: int) -> None:
        """Advance one control tick with the given duties held constant [duty/255]."""
        p = self.p
        if not self._noise:  # five standard normals per tick, drawn in blocks (determinism:
            # the sequence depends on the seed only, not on the parameters)
            self._noise = self.rng.standard_normal((_NOISE_BLOCK, 5)).tolist()
            self._noise.reverse()
        n = self._noise.pop()
        w_start = (float(self.omega[0]), float(self.omega[1]))
        pwm_left, pwm_right = self.wired_duties(pwm_left, pwm_right)
        vl = self.duty_to_voltage(pwm_left) + p.motor.noise_v * n[0]
        vr = self.duty_to_voltage(pwm_right) + p.motor.noise_v * n[1]
        self.voltage[0] = vl
        self.voltage[1] = vr
        # slip processes (held over the tick), Ornstein-Uhlenbeck
        sl = p.slip
        a, b = self._ou_a, self._ou_b
        mean = sl.longitudinal_mean
        sd = b * sl.longitudinal_std
        s_l = mean + a * (float(self.slip[0]) - mean) + sd * n[2]
        s_r = mean + a * (float(self.slip[1]) - mean) + sd * n[3]
        self.slip[0] = s_l
        self.slip[1] = s_r
        self.v_lat_noise = a * self.v_lat_noise + b * sl.lateral_noise_mm_s / 1000.0 * n[4]
        # effective travel per radian of each wheel [m/rad]
        q_l = self.r_m[0] * (1.0 - s_l)
        q_r = self.r_m[1] * (1.0 - s_r)
        inv_b = 1.0 / self.b_m
        h = self.h_s
        tau = self.tau
        seg_l = self._segments(0, vl)
        seg_r = self._segments(1, vr)
        th0 = self.theta_rad
        # lateral skid per substep [m]: v_lat h with v_lat = -k v omega, v = ds/h, omega = dth/h
        lat_k = -sl.lateral_gain_s / h
        lat_n = self.v_lat_noise * h
        fast = seg_l is not None and seg_r is not None and not self._force_general
        if seg_l is not None and seg_r is not None and fast:
            # Fast path: phi_i(t) = ss_i t + c_i tau (1 - e^(-t/tau)). Per-substep travel and
            # heading change are affine in d_k = e_(k-1) - e_k: ds_k = A + B d_k,
            # dth_k = G + D d_k; the heading at mid-substep is affine in the basis too. So the
            # arc chord ds (1 - dth^2/24) (the sinc series; the dth^4/1920 term is < 1e-10 for
            # |dth| < 0.02 rad) and the lateral skid are polynomials in d_k: one matrix product
            # over a precomputed basis gives every substep at once.
            ss_l, c_l = seg_l
            ss_r, c_r = seg_r
            A = 0.5 * (q_l * ss_l + q_r * ss_r) * h
            B = 0.5 * tau * (q_l * c_l + q_r * c_r)
            a_t = (q_r * ss_r - q_l * ss_l) * inv_b
            D = tau * (q_r * c_r - q_l * c_l) * inv_b
            G = a_t * h
            fast = abs(G) + abs(D) * self._d_max < 0.02
        if seg_l is not None and seg_r is not None and fast:
            k24 = 1.0 / 24.0
            # chord_k = c0 + c1 d + c2 d^2 + c3 d^3, lateral_k = l0 + l1 d + l2 d^2,
            # heading at mid-substep th0 + a_t t_mid + D (1 - e)_mid
            c0 = A - A * G * G * k24
            c1 = B - (2.0 * A * G * D + B * G * G) * k24
            c2 = -(A * D * D + 2.0 * B * G * D) * k24
            c3 = -B * D * D * k24
            l0 = lat_k * A * G + lat_n
            l1 = lat_k * (A * D + B * G)
            l2 = lat_k * B * D
            if self._loop_basis is not None:  # few substeps: a plain loop is fastest
                cos, sin = math.cos, math.sin
                dx = dy = 0.0
                for d, tmid, omid in self._loop_basis:
                    th = th0 + a_t * tmid + D * omid
                    ch = c0 + d * (c1 + d * (c2 + d * c3))
                    lt = l0 + d * (l1 + d * l2)
                    co = cos(th)
                    si = sin(th)
                    dx += ch * co - lt * si
                    dy += ch * si + lt * co
                dz = complex(dx, dy)
            else:
                coef = np.array(
                    [
                        [c0 + 1j * l0, th0],
                        [c1 + 1j * l1, 0],
                        [c2 + 1j * l2, 0],
                        [c3, 0],
                        [0, a_t],
                        [0, D],
                    ]
                )
                r = self._basis @ coef
                dz = complex(r[:, 0] @ np.exp(1j * r[:, 1].real))
            e_end = self._e_end
            self.theta_rad = th0 + a_t * self.tick_s + D * (1.0 - e_end)
            dphi_l = ss_l * self.tick_s + c_l * tau * (1.0 - e_end)
            dphi_r = ss_r * self.tick_s + c_r * tau * (1.0 - e_end)
            self.omega[0] = ss_l + c_l * e_end
            self.omega[1] = ss_r + c_r * e_end
            if self.record_substeps:
                ome = tau * self._one_minus_e
                self.substep_phi = np.vstack(
                    [ss_l * self._t + c_l * ome, ss_r * self._t + c_r * ome]
                )
        else:
            if seg_l is None:
                phi_l = self._motor_general(0, vl)
            else:
                phi_l = seg_l[0] * self._t + seg_l[1] * tau * self._one_minus_e
                self.omega[0] = seg_l[0] + seg_l[1] * self._e_end
            if seg_r is None:
                phi_r = self._motor_general(1, vr)
            else:
                phi_r = seg_r[0] * self._t + seg_r[1] * tau * self._one_minus_e
                self.omega[1] = seg_r[0] + seg_r[1] * self._e_end
            d_l = np.diff(phi_l, prepend=0.0) * q_l
            d_r = np.diff(phi_r, prepend=0.0) * q_r
            ds = 0.5 * (d_l + d_r)
            dth = (d_r - d_l) * inv_b
            th_end = th0 + np.cumsum(dth)
            th_mid = th_end - 0.5 * dth
            chord = ds * np.sinc(dth / TWO_PI)  # exact arc: ds sin(dth/2) / (dth/2)
            dlat = lat_k * ds * dth + lat_n
            dz = complex((chord + 1j * dlat) @ np.exp(1j * th_mid))
            self.theta_rad = float(th_end[-1])
            dphi_l = float(phi_l[-1])
            dphi_r = float(phi_r[-1])
            if self.record_substeps:
                self.substep_phi = np.vstack([phi_l, phi_r])
        self.x_m += dz.real
        self.y_m += dz.imag
        self.phi[0] += dphi_l
        self.phi[1] += dphi_r
        self.t_s += self.tick_s
        if p.traction.enabled:
            self._traction(w_start, q_l, q_r)

    def _traction(self, w_start: tuple[float, float], q_l: float, q_r: float) -> None:
        """Friction circle over the tick just integrated: move the true pose by what the wheels
        could not transmit (the wheel angles, and so the encoders, stay as they turned).

        With grip, each contact point moves at its wheel's ground-equivalent speed
        ``g_i = q_i omega_i`` (``q_i`` travel per radian, random slip included). The tick
        demands the accelerations ``a_i = (g_i(end) - u_i) / T`` from the contact speeds
        ``u_i`` at its start, i.e. per wheel the longitudinal force
        ``F_i = m (a_l + a_r) / 4 -+ I (a_r - a_l) / b^2`` (linear and yaw acceleration) and
        the lateral force ``m (v omega - v_slide / T) / 2`` (centripetal, and stopping a
        sideways slide). A wheel whose demand exceeds ``mu N`` transmits ``mu N`` in the same
        direction (both components scaled); the transmitted forces give the contact speeds at
        the tick's end, and the difference between the travel they make (trapezoid) and the
        wheels' is added to the pose (and the sideways slide as lateral travel).
        """
        tp = self.p.traction
        T = self.tick_s
        m, inertia, b = tp.mass_kg, tp.yaw_inertia_kg_m2, self.b_m
        g0l, g0r = q_l * w_start[0], q_r * w_start[1]
        g1l, g1r = q_l * float(self.omega[0]), q_r * float(self.omega[1])
        ul, ur = self.ground_speed
        al, ar = (g1l - ul) / T, (g1r - ur) / T
        f_sum = 0.25 * m * (al + ar)  # half the linear-acceleration force: per wheel
        f_diff = inertia * (ar - al) / (b * b)
        fl, fr = f_sum - f_diff, f_sum + f_diff
        v_mid = 0.25 * (ul + ur + g1l + g1r)
        w_mid = 0.5 * ((ur - ul) + (g1r - g1l)) / b
        a_c = v_mid * w_mid
        vs = self.slide_speed
        f_lat = 0.5 * m * (a_c - vs / T)
        cap = tp.wheel_force_max_n
        kl = min(1.0, cap / max(math.hypot(fl, f_lat), 1e-300))
        kr = min(1.0, cap / max(math.hypot(fr, f_lat), 1e-300))
        slipping = kl < 1.0 or kr < 1.0
        self.traction_slipping = slipping
        if not slipping and not self._lagging:
            self.ground_speed = [g1l, g1r]  # grip: the integration above is the motion
            return
        if slipping:
            self.slip_ticks += 1
        fl, fr = kl * fl, kr * fr
        a_lin = (fl + fr) / m
        d_a = (fr - fl) * b * b / (2.0 * inertia)
        u1l = ul + (a_lin - 0.5 * d_a) * T
        u1r = ur + (a_lin + 0.5 * d_a) * T
        vs1 = vs + ((kl + kr) * f_lat / m - a_c) * T
        # travel the contact points make beyond (or short of) the wheels' [m]
        dsl = 0.5 * T * ((ul - g0l) + (u1l - g1l))
        dsr = 0.5 * T * ((ur - g0r) + (u1r - g1r))
        lat = 0.5 * T * (vs + vs1)
        dth = (dsr - dsl) / b
        th = self.theta_rad + 0.5 * dth
        ds = 0.5 * (dsl + dsr)
        c, s = math.cos(th), math.sin(th)
        self.x_m += ds * c - lat * s
        self.y_m += ds * s + lat * c
        self.theta_rad += dth
        if slipping:
            self.ground_speed = [u1l, u1r]
            self.slide_speed = vs1
        else:  # grip again: the contact points move with the wheels from here on
            self.ground_speed = [g1l, g1r]
            self.slide_speed = 0.0
        self._lagging = slipping

    def wheel_speed_mm_s(self) -> tuple[float, float]:
        """True wheel rim speeds (left, right) [mm/s] (slip not included)."""
        return (
            float(self.omega[0]) * self.r_m[0] * 1000.0,
            float(self.omega[1]) * self.r_m[1] * 1000.0,
        )
