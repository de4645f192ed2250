"""A 3-DOF (surge, sway, yaw) marine vehicle for the paper's future work (issue 12).

The plant is Fossen's vectorial model in the relative-velocity form

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau + tau_wind,     nu_r = nu - nu_c,
    eta_dot = J(psi) nu,                                            eta = (x, y, psi),

(Fossen 2021, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., Wiley:
Ch. 3 for the rigid body, Ch. 6 for added mass, Coriolis and damping -- the chapters otter.py's
comments name -- and the chapter on environmental forces (Ch. 10) for current and wind), with
M = M_RB + M_A, C = C_RB + C_A and D(nu_r) = linear + quadratic damping + strip-theory cross-flow drag, driven by two fixed
propellers with thrust k n|n| and a first-order shaft-speed lag. The default parameter set in
conf/config.yaml (section ``marine``) is the Maritime Robotics Otter USV as modelled in Fossen's
Python Vehicle Simulator (``vehicles/otter.py``, the version with T_n = 0.1 s and T_sway = 1 s),
reduced by hand from its 6-DOF matrices to 3 DOF (section "Reduction" below).

Frames. The paper works in a plane with x, y and a heading psi measured counter-clockwise from
the x axis, so the body frame here is x forward, y to **port** and z **up** (Fossen's books use
NED with y to starboard). The equations above have the same form in both right-handed frames;
the Otter data are port/starboard symmetric (y_g = 0), so the only visible change is that the
port propeller sits at y = +l and the starboard one at y = -l, so the yaw moment is
N = l (T_stbd - T_port) (more starboard thrust turns the bow to port, i.e. psi increases).

Plant state (``MarinePlant.state_names``): x, y (m), psi (rad), surge u, sway v (m/s), yaw rate
r (rad/s), shaft speeds n_port, n_stbd (rad/s). Inputs: the shaft-speed commands n_port_cmd,
n_stbd_cmd (rad/s), passed through the dead zone, the saturation and the lag. The inner loop
(`MarineInnerLoop`) turns the guidance command (v, omega) into those two commands.

Reduction of otter.py's 6-DOF model to 3 DOF (surge 1, sway 2, yaw 6 of Fossen's
(u, v, w, p, q, r); the values are in conf/config.yaml, checked by tests/test_marine.py, which
rebuilds the 6x6 matrices from otter.py's primitives with numpy and extracts rows/columns 1, 2, 6):

* Mass: m = 55 kg hull + 25 kg payload = 80 kg. CG of the loaded hull
  r_g = (55 (0.2, 0, -0.2) + 25 (0.05, 0, -0.35)) / 80 = (0.153125, 0, -0.246875) m; only x_g is
  kept (z_g couples surge/sway to pitch/roll, which are dropped).
* Inertia: otter.py's I_g = 55 diag(R44^2, R55^2, R66^2) - 55 S(r_g)^2 - 25 S(r_p)^2 with
  R66 = L/4 gives I_g,zz = 15.10210 kg m^2; M_RB = H(r_g)' diag(80 I3, I_g) H(r_g) then has the
  3-DOF entries m11 = m22 = 80, m26 = m x_g = 12.25 kg m, m66 = I_g,zz + m x_g^2 = 16.97788 kg m^2
  (this is ``hull.I_z``, about CO). Dropped: the roll/pitch rows, I_g,xz and every z_g coupling.
* Added mass (otter.py's "best practice" ratios): X_udot = -0.1 * 55 = -5.5 kg,
  Y_vdot = -1.5 * 55 = -82.5 kg, N_rdot = -1.7 I_g,zz = -25.67357 kg m^2; Z_wdot, K_pdot, M_qdot
  dropped. M = M_RB + M_A = [[85.5, 0, 0], [0, 162.5, 12.25], [0, 12.25, 42.65145]].
* Linear damping: X_u = -24.4 g / U_max with U_max = 6 kn = 3.0864 m/s -> -77.55443 kg/s;
  Y_v = -M22 / T_sway, T_sway = 1 s -> -162.5 kg/s; N_r = -M66 / T_yaw, T_yaw = 1 s ->
  -42.65145 kg m^2/s; the heave/roll/pitch terms Z_w, K_p, M_q dropped. Quadratic yaw damping:
  otter.py adds -10 D66 |r| r with D66 = -N_r, i.e. N_rr = 10 N_r = -426.5145 kg m^2; X_uu = Y_vv = 0 (none in
  otter.py; sway's nonlinear damping is the cross-flow drag).
* Cross-flow drag: otter.py calls crossFlowDrag(L, B_pont = 0.25 m, T, nu_r) with draft
  T = (80 / 1025) / (2 Cb B_pont L) = 0.19512 m (Cb = 0.4), rho = 1026 (the value inside
  gnc.py), 20 strips, C_d from Hoerner's curve at B_pont / (2T) = 0.6406 -> 1.00418 (linear
  interpolation in the simulator's table). Like otter.py it uses one pontoon's beam for C_d and
  does not double the drag for the two pontoons.
* Dropped with heave/roll/pitch: the restoring matrix G and all hydrostatics; eta reduces to
  (x, y, psi) and J(psi) to the planar rotation. Also dropped: otter.py's payload load g_0, the
  payload's weight m_p g = 25 x 9.81 N rotated into the body frame by the roll/pitch/yaw rotation
  (the payload load in ``Otter.dynamics``, PythonVehicleSimulator commit c717e07, 2025). At the static trim pitch of
  the 6-DOF model its body-x component is about +6.4 N forward, a force nothing balances on flat
  water, so anyone running otter.py beside this plant sees a faster hull: at 70/70 rad/s on both
  shafts the steady surge speed is 1.49 m/s in otter.py and 1.40 m/s here (6-7 %). Without that
  term the two agree within 7 cm and 0.6 deg over 60 s of turns (issue 21's independent check;
  cut to surge, sway and yaw, otter.py and this model agree to 1e-4 m over 60 s).
* The rigid-body Coriolis term C_RB(nu_r) nu_r is **the same** as otter.py's, not a difference:
  otter.py builds C_RB at the CG from the angular rates alone (m S(omega) and -S(I_g omega),
  Fossen 2021, Ch. 3) and multiplies it by nu_r; an irrotational current leaves
  the angular rates unchanged (nu_r and nu share r), so C_RB(nu) = C_RB(nu_r), which is also what
  Fossen (2021, Ch. 10) shows for a constant irrotational current (M_RB nu_dot + C_RB(nu) nu =
  M_RB nu_r_dot + C_RB(nu_r) nu_r).
* The one difference on purpose: the reverse thrust coefficient is used when inverting reverse
  thrust in the allocation (otter.py's allocation uses k_forward for both signs).

Everything on the per-step path uses Python floats and ``math`` (no small numpy arrays), so that
a closed-loop step costs tens of microseconds.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from blfmpc.errors import (ConfigError, require_angle, require_choice, require_finite, require_keys, require_length, require_nonnegative,
                           require_positive)

SECTION = "marine"
ALLOCATIONS = ("surge_priority", "yaw_priority", "independent")


# ----------------------------------------------------------------------------------------
# Parameters (frozen dataclasses, no defaults: every value comes from conf/config.yaml)
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Hull:
    """Rigid body, added mass and damping in 3 DOF, about the body origin CO (midship).

    M_RB = [[m, 0, 0], [0, m, m x_g], [0, m x_g, I_z]] (Fossen 2021, Ch. 3, in 3 DOF),
    M_A = -diag(X_udot, Y_vdot, N_rdot); linear damping -diag(X_u, Y_v, N_r) and quadratic
    -diag(X_uu |u_r|, Y_vv |v_r|, N_rr |r|) in Fossen's sign convention (derivatives <= 0)."""

    length: float   # m, L (also the strip-theory length of the cross-flow drag)
    beam: float     # m, B
    mass: float     # kg, m (hull + payload)
    x_g: float      # m, longitudinal centre of gravity ahead of CO
    I_z: float      # kg m^2, yaw moment of inertia about CO
    X_udot: float   # kg, added mass in surge (<= 0)
    Y_vdot: float   # kg, added mass in sway (<= 0)
    N_rdot: float   # kg m^2, added inertia in yaw (<= 0)
    X_u: float      # kg/s, linear surge damping (<= 0)
    Y_v: float      # kg/s, linear sway damping (<= 0)
    N_r: float      # kg m^2/s, linear yaw damping (<= 0)
    X_uu: float     # kg/m, quadratic surge damping (<= 0)
    Y_vv: float     # kg/m, quadratic sway damping (<= 0)
    N_rr: float     # kg m^2, quadratic yaw damping (<= 0)

    def __post_init__(self) -> None:
        k = f"{SECTION}.hull"
        for name in ("length", "beam", "mass", "I_z"):
            require_positive(f"{k}.{name}", getattr(self, name))
        require_finite(f"{k}.x_g", self.x_g)
        for name in ("X_udot", "Y_vdot", "N_rdot", "X_u", "Y_v", "N_r", "X_uu", "Y_vv", "N_rr"):
            v = require_finite(f"{k}.{name}", getattr(self, name))
            if v > 0.0:
                raise ConfigError(f"{k}.{name}", getattr(self, name),
                                  "must be <= 0 (Fossen's sign convention: added mass and damping derivatives are negative)")
        m11, m22, m23, m33 = self.mass_entries
        minors = (m11, m22, self.sway_yaw_det)
        if not all(x > 0.0 for x in minors):
            raise ConfigError(f"{k}.mass_matrix", [[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]],
                              "M = M_RB + M_A must be positive definite (leading minors m11, m22, "
                              "m22 m33 - m23^2 > 0)")

    @property
    def sway_yaw_det(self) -> float:
        """m22 m33 - m23^2, the determinant of M's sway-yaw block (inverted in closed form by the
        plant, the inner loop and the observer)."""
        _, m22, m23, m33 = self.mass_entries
        return m22 * m33 - m23 * m23

    @property
    def mass_entries(self) -> tuple[float, float, float, float]:
        """(m11, m22, m23, m33) of M = M_RB + M_A (M is symmetric, m12 = m13 = 0)."""
        m = self.mass
        return (m - self.X_udot, m - self.Y_vdot, m * self.x_g, self.I_z - self.N_rdot)

    def mass_matrix(self) -> np.ndarray:
        m11, m22, m23, m33 = self.mass_entries
        return np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])


MAX_STRIPS = 1000
"""Most cross-flow strips (``marine.crossflow.strips``): gnc.py uses 20; the section sums are
Python lists of strips + 1 entries (10^9 ran out of memory), and 1000 strips are 2 mm wide on
the 2 m hull, far finer than the drag integral resolves."""


@dataclass(frozen=True)
class CrossFlow:
    """Strip-theory cross-flow drag (Fossen 2021, Ch. 6; ``crossFlowDrag`` in the Python
    Vehicle Simulator's gnc.py): sway force and yaw moment of 2-D drag on ``strips + 1`` sections
    x_i = -L/2 + i L/strips, each of width L/strips."""

    rho: float      # kg/m^3, water density used in the drag integral
    draft: float    # m, T
    beam: float     # m, the section beam entering the Hoerner coefficient (one pontoon)
    cd_2d: float    # -, 2-D cross-flow drag coefficient (Hoerner's curve at B/(2T))
    strips: int     # number of strips

    def __post_init__(self) -> None:
        k = f"{SECTION}.crossflow"
        require_nonnegative(f"{k}.rho", self.rho)
        require_positive(f"{k}.draft", self.draft)
        require_positive(f"{k}.beam", self.beam)
        require_nonnegative(f"{k}.cd_2d", self.cd_2d)
        if isinstance(self.strips, bool) or not isinstance(self.strips, int) or self.strips < 1:
            raise ConfigError(f"{k}.strips", self.strips, "must be an integer >= 1")
        if self.strips > MAX_STRIPS:
            raise ConfigError(f"{k}.strips", self.strips, f"must be at most {MAX_STRIPS} (the sections are held in "
                                                           "lists of strips + 1; 1000 strips are 2 mm on the 2 m hull)")


@dataclass(frozen=True)
class Propellers:
    """Two fixed propellers at y = +y (port) and y = -y (starboard), thrust k n|n| with k_forward
    for n >= 0 and k_reverse for n < 0, shaft speed limited to [n_min, n_max] and lagging its
    reference with a first-order time constant."""

    y: float             # m, lateral lever arm of each propeller
    k_forward: float     # N s^2 / rad^2
    k_reverse: float     # N s^2 / rad^2
    n_min: float         # rad/s (< 0)
    n_max: float         # rad/s (> 0)
    time_constant: float  # s, T_n

    def __post_init__(self) -> None:
        k = f"{SECTION}.propeller"
        for name in ("y", "k_forward", "k_reverse", "n_max", "time_constant"):
            require_positive(f"{k}.{name}", getattr(self, name))
        if require_finite(f"{k}.n_min", self.n_min) >= 0.0:
            raise ConfigError(f"{k}.n_min", self.n_min, "must be < 0 (reverse shaft-speed limit)")


@dataclass(frozen=True)
class DeadZone:
    """The standard piecewise-linear dead zone (e.g. Tao & Kokotovic 1994, *IEEE TAC* 39(1)):

        DZ(n) = m_right (n - b_right)   n >= b_right
                0                       b_left < n < b_right
                m_left  (n - b_left)    n <= b_left,

    with break points b_left <= 0 <= b_right (rad/s) and slopes m_left, m_right > 0."""

    b_left: float    # rad/s
    b_right: float   # rad/s
    m_left: float    # -
    m_right: float   # -

    def __post_init__(self) -> None:
        k = f"{SECTION}.deadzone"
        if require_finite(f"{k}.b_left", self.b_left) > 0.0:
            raise ConfigError(f"{k}.b_left", self.b_left, "must be <= 0")
        if require_finite(f"{k}.b_right", self.b_right) < 0.0:
            raise ConfigError(f"{k}.b_right", self.b_right, "must be >= 0")
        require_positive(f"{k}.m_left", self.m_left)
        require_positive(f"{k}.m_right", self.m_right)


@dataclass(frozen=True)
class Current:
    """Spatially uniform (hence irrotational) current in the inertial frame:

        V_c(t)    = speed + speed_amplitude sin(2 pi t / period + phi_V)
        beta_c(t) = direction + direction_amplitude sin(2 pi t / period + phi_beta),

    beta_c = the direction the water flows *towards*, CCW from the x axis (rad). The phases are
    drawn once from ``numpy.random.default_rng(seed)``, so a run is deterministic; with zero
    amplitudes the current is constant."""

    speed: float                # m/s
    direction: float            # rad
    speed_amplitude: float      # m/s (<= speed)
    direction_amplitude: float  # rad
    period: float               # s
    seed: int

    def __post_init__(self) -> None:
        k = f"{SECTION}.current"
        require_nonnegative(f"{k}.speed", self.speed)
        require_angle(f"{k}.direction", self.direction)
        amp = require_nonnegative(f"{k}.speed_amplitude", self.speed_amplitude)
        if amp > self.speed:
            raise ConfigError(f"{k}.speed_amplitude", self.speed_amplitude,
                              f"must be <= {k}.speed = {self.speed!r} (the current speed stays >= 0)")
        require_nonnegative(f"{k}.direction_amplitude", self.direction_amplitude)
        require_positive(f"{k}.period", self.period)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"{k}.seed", self.seed, "must be an integer >= 0")

    def phases(self) -> tuple[float, float]:
        rng = np.random.default_rng(self.seed)
        a, b = rng.uniform(0.0, 2.0 * math.pi, size=2)
        return float(a), float(b)


@dataclass(frozen=True)
class Wind:
    """Constant wind with Fossen's trigonometric coefficient approximation (Fossen 2021, Ch. 10,
    wind forces and moments): with the hull's velocity relative to the air (u_rw, v_rw), V_rw its norm,
    gamma_rw = -atan2(v_rw, u_rw) and q = rho_air V_rw^2 / 2,

        X = -c_x cos(gamma_rw) q A_F,  Y = c_y sin(gamma_rw) q A_L,  N = c_n sin(2 gamma_rw) q A_L L_oa.

    ``direction`` = where the wind blows towards, CCW from x (rad)."""

    speed: float          # m/s
    direction: float      # rad
    rho_air: float        # kg/m^3
    area_frontal: float   # m^2, A_F (projected, above water)
    area_lateral: float   # m^2, A_L
    length_oa: float      # m, L_oa
    c_x: float            # -
    c_y: float            # -
    c_n: float            # -

    def __post_init__(self) -> None:
        k = f"{SECTION}.wind"
        require_nonnegative(f"{k}.speed", self.speed)
        require_angle(f"{k}.direction", self.direction)
        for name in ("rho_air", "area_frontal", "area_lateral", "length_oa", "c_x", "c_y"):
            require_nonnegative(f"{k}.{name}", getattr(self, name))
        require_finite(f"{k}.c_n", self.c_n)


@dataclass(frozen=True)
class InnerLoopGains:
    """Closed-loop natural frequency and damping of the surge-speed and yaw-rate error dynamics
    e_ddot + 2 zeta omega e_dot + omega^2 e = 0 (PI on the speed errors after the model-based
    feed-forward; `MarineInnerLoop`)."""

    omega_u: float   # rad/s
    zeta_u: float    # -
    omega_r: float   # rad/s
    zeta_r: float    # -
    anti_windup: bool  # hold the integrators while the allocation cuts the demand back
    allocation: str  # surge_priority | yaw_priority | independent (`allocate`)

    def __post_init__(self) -> None:
        k = f"{SECTION}.inner_loop"
        for name in ("omega_u", "zeta_u", "omega_r", "zeta_r"):
            require_positive(f"{k}.{name}", getattr(self, name))
        if not isinstance(self.anti_windup, bool):
            raise ConfigError(f"{k}.anti_windup", self.anti_windup, "must be true or false")
        require_choice(f"{k}.allocation", self.allocation, ALLOCATIONS)


@dataclass(frozen=True)
class RobustParams:
    """Issue 21, beyond the paper: the robust variant's plant-side parts, each off by default.

    ``observer``: the current observer (`CurrentObserver`) runs in the inner loop and the
    guidance's heading becomes the *course* of a virtual unicycle: the plant gains the state
    ``psi`` = chi (integrated from the guidance's omega, the third input ``course_rate_cmd``) and
    names the hull's heading ``heading``; the inner loop commands the velocity through the water
    that gives the guided velocity over ground v (cos chi, sin chi) (`MarineInnerLoop`).
    ``observer_gain``: l (1/s) of the observer's current channel; ``heading_gain``: k_psi (1/s)
    of the hull heading's pull towards the through-water direction.
    ``deadzone_inverse``: the shaft commands pass through the inverse of the configured dead
    zone (`dead_zone_inverse`) before the plant's dead zone.
    ``reverse_hold`` (with the observer): the hull's heading reference is whichever of the two
    alignments with its commanded through-water velocity (bow first or stern first) is nearer its
    heading (`hold_heading`); going stern first, its surge through the water is negative (the
    surge command over ground, the guided velocity's projection on the heading, is 0 at a stop)."""

    observer: bool
    observer_gain: float     # 1/s
    heading_gain: float      # 1/s
    deadzone_inverse: bool
    reverse_hold: bool = False

    def __post_init__(self) -> None:
        k = f"{SECTION}.robust"
        for name in ("observer", "deadzone_inverse", "reverse_hold"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{k}.{name}", getattr(self, name), "must be true or false")
        require_positive(f"{k}.observer_gain", self.observer_gain)
        require_positive(f"{k}.heading_gain", self.heading_gain)
        if self.reverse_hold and not self.observer:   # the choice of end is made on the observer's through-water command
            raise ConfigError(f"{k}.reverse_hold", True, f"needs {k}.observer = true (it aligns the hull with the "
                              "observer's through-water command)")


def top_speed(X_u: float) -> float:
    """The hull's top speed (m/s), U_max = 24.4 g / -X_u: Fossen's otter.py sets the surge damping
    X_u = -24.4 g / U_max (Fossen 2021, Handbook of Marine Craft Hydrodynamics and Motion Control;
    the PythonVehicleSimulator's Otter), so U_max follows from ``marine.hull.X_u`` (infinite for
    X_u = 0, no linear damping)."""
    return math.inf if X_u == 0.0 else 24.4 * 9.81 / -float(X_u)


@dataclass(frozen=True)
class MarineParams:
    """The ``marine`` section (conf/config.yaml): the groups hull, crossflow, propeller,
    deadzone, current, wind, inner_loop and robust (each a dataclass above), footprint_radius (the
    collision radius) and safety_radius (the obstacle inflation before the models are built)."""

    hull: Hull
    crossflow: CrossFlow
    propeller: Propellers
    deadzone: DeadZone
    current: Current
    wind: Wind
    inner_loop: InnerLoopGains
    robust: RobustParams
    footprint_radius: float | None   # m; None = half the diagonal of the L x B rectangle
    safety_radius: float | None      # m; obstacle shapes are enlarged by it before the models are built; None = radius

    def __post_init__(self) -> None:
        dz, pr = self.deadzone, self.propeller
        if dz.b_left <= pr.n_min:
            raise ConfigError(f"{SECTION}.deadzone.b_left", dz.b_left,
                              f"must be > {SECTION}.propeller.n_min = {pr.n_min!r} (dead zone wider than the command range)")
        if dz.b_right >= pr.n_max:
            raise ConfigError(f"{SECTION}.deadzone.b_right", dz.b_right,
                              f"must be < {SECTION}.propeller.n_max = {pr.n_max!r} (dead zone wider than the command range)")
        if self.footprint_radius is not None:
            require_length(f"{SECTION}.footprint_radius", self.footprint_radius)
        if self.safety_radius is not None:
            require_length(f"{SECTION}.safety_radius", self.safety_radius, zero=True)
        u_max = top_speed(self.hull.X_u)
        cur = self.current
        if cur.speed + cur.speed_amplitude >= u_max:
            raise ConfigError(f"{SECTION}.current.speed", cur.speed,
                              f"plus speed_amplitude must be below the hull's top speed 24.4 g / -hull.X_u = "
                              f"{u_max:.4g} m/s (otter.py): a faster current carries the hull off")

    @property
    def radius(self) -> float:
        """Collision radius (m): the configured one, else half the L x B diagonal."""
        if self.footprint_radius is not None:
            return float(self.footprint_radius)
        return 0.5 * math.hypot(self.hull.length, self.hull.beam)

    @property
    def inflation(self) -> float:
        """Radius (m) by which the obstacles' shapes are enlarged before each method builds its
        model (the configured ``safety_radius``, else the collision radius)."""
        return self.radius if self.safety_radius is None else float(self.safety_radius)


_GROUPS = {"hull": Hull, "crossflow": CrossFlow, "propeller": Propellers, "deadzone": DeadZone,
           "current": Current, "wind": Wind, "inner_loop": InnerLoopGains,
           "robust": RobustParams}


def _build(cls: type, section: Any, key: str):
    if not isinstance(section, Mapping):
        raise ConfigError(key, section, "must be a mapping")
    names = [f.name for f in dataclasses.fields(cls)]
    require_keys(key, section, names, listing="expected")
    return cls(**{n: section[n] for n in names})


def marine_params(section: Mapping) -> MarineParams:
    """Build and validate `MarineParams` from the ``marine`` section of the config; every
    bad value raises `ConfigError` naming its key path (``marine.hull.mass = -1.0: must
    be > 0``)."""
    if not isinstance(section, Mapping):
        raise ConfigError(SECTION, section, "must be a mapping")
    require_keys(SECTION, section, list(_GROUPS) + ["footprint_radius", "safety_radius"], listing="expected")
    parts = {g: _build(cls, section[g], f"{SECTION}.{g}") for g, cls in _GROUPS.items()}
    return MarineParams(**parts, footprint_radius=section["footprint_radius"], safety_radius=section["safety_radius"])


# ----------------------------------------------------------------------------------------
# Actuator maps (scalars; pure)
# ----------------------------------------------------------------------------------------
def dead_zone(n: float, dz: DeadZone) -> float:
    """The piecewise-linear dead zone DZ(n) of `DeadZone` (rad/s -> rad/s)."""
    if n >= dz.b_right:
        return dz.m_right * (n - dz.b_right)
    if n <= dz.b_left:
        return dz.m_left * (n - dz.b_left)
    return 0.0


def dead_zone_inverse(n_d: float, dz: DeadZone) -> float:
    """The dead-zone inverse of Tao & Kokotovic (1994, IEEE TAC 39(1)) for known parameters, as
    [11] compensates the dead zone: DZ^-1(n_d) = n_d / m_right + b_right for n_d > 0,
    n_d / m_left + b_left for n_d < 0, 0 at n_d = 0, so that DZ(DZ^-1(n_d)) = n_d for every n_d
    (rad/s -> rad/s)."""
    if n_d > 0.0:
        return n_d / dz.m_right + dz.b_right
    if n_d < 0.0:
        return n_d / dz.m_left + dz.b_left
    return 0.0


def hold_heading(psi_w: float, psi: float) -> float:
    """Issue 21, ``robust.reverse_hold``: of the two headings that align the hull with its
    commanded through-water velocity w (psi_w = atan2(w): bow first; psi_w + pi: stern first,
    the surge through the water then negative), the one nearer the heading psi (bow first on a tie).
    An underactuated hull holds station only aligned with the current (Fossen & Strand 2001,
    "Nonlinear passive weather optimal positioning control (WOPC) system for ships and rigs:
    experimental results", Automatica 37(5): heading into the environmental force or opposite
    it), and it makes the commanded velocity over ground only once aligned with w; turning the
    bow through up to pi at the yaw-rate limit leaves the sway free for up to pi / r_max (11 s
    at 0.28 rad/s) while the current carries the hull sideways, the nearer alignment is at most
    pi / 2 away."""
    if abs(math.remainder(psi_w - psi, 2.0 * math.pi)) <= 0.5 * math.pi:
        return psi_w
    return math.remainder(psi_w + math.pi, 2.0 * math.pi)


def saturate(n: float, lo: float, hi: float) -> float:
    """Clip n to [lo, hi]."""
    return lo if n < lo else hi if n > hi else n


def thrust(n: float, k_forward: float, k_reverse: float) -> float:
    """Propeller thrust T = k n|n| (N), k = k_forward for n >= 0, k_reverse for n < 0
    (otter.py: experimental bollard-pull fit)."""
    return k_forward * n * n if n >= 0.0 else -k_reverse * n * n


def thrust_inverse(T: float, k_forward: float, k_reverse: float) -> float:
    """The shaft speed n with thrust(n) = T (rad/s)."""
    return math.sqrt(T / k_forward) if T >= 0.0 else -math.sqrt(-T / k_reverse)


def shaft_reference(n_cmd: float, dz: DeadZone, pr: Propellers) -> float:
    """What the shaft-speed servo tracks: the command through the dead zone, then saturated."""
    return saturate(dead_zone(n_cmd, dz), pr.n_min, pr.n_max)


# ----------------------------------------------------------------------------------------
# Forces (scalars; pure)
# ----------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=16)
def _strip_sums(length: float, strips: int) -> tuple[tuple[float, ...], ...]:
    """Prefix sums P_p[j] = sum_{i<j} x_i^p, p = 0..3, over the sections x_i = -L/2 + i L/strips."""
    dx = length / strips
    xs = [-0.5 * length + i * dx for i in range(strips + 1)]
    out = []
    for p in range(4):
        acc, pref = 0.0, [0.0]
        for x in xs:
            acc += x ** p
            pref.append(acc)
        out.append(tuple(pref))
    return tuple(out)


def crossflow_drag(v_r: float, r: float, length: float, cf: CrossFlow) -> tuple[float, float]:
    """Cross-flow drag (Y, N) by strip theory: Y = -sum_i q_i dx, N = -sum_i x_i q_i dx with
    q_i = rho T C_d |w_i| w_i / 2, w_i = v_r + x_i r, on x_i = -L/2 + i dx, i = 0..n, dx = L/n
    (the Python Vehicle Simulator's ``crossFlowDrag``).

    Evaluated without the loop: w_i is linear in i, so its sign changes once; on each side
    sum w_i^2 and sum x_i w_i^2 are combinations of the power sums of x_i (prefix sums cached per
    (L, n)). Equal to the strip loop up to rounding (tests/test_marine.py)."""
    if not (math.isfinite(v_r) and math.isfinite(r)):
        return math.nan, math.nan   # a state that left the floats (e.g. rk4 at sim.dt = 1 s): NaN on, the loop's `diverged`
    n = cf.strips
    dx = length / n
    c = 0.5 * cf.rho * cf.draft * cf.cd_2d * dx
    P0, P1, P2, P3 = _strip_sums(length, n)
    m = n + 1
    # [a, b): the sections with w_i >= 0. When |v_r| >= |r| L/2 no section changes sign (and
    # -v_r/r below is then never formed, so a tiny r cannot overflow).
    half = 0.5 * length
    if abs(v_r) >= abs(r) * half:
        a, b = (0, m) if v_r >= 0.0 else (0, 0)
    elif r > 0.0:
        a, b = min(m, max(0, math.ceil((-v_r / r + half) / dx))), m
    else:
        a, b = 0, min(m, max(0, math.floor((-v_r / r + half) / dx) + 1))
    vv, vr2, rr = v_r * v_r, 2.0 * v_r * r, r * r
    S0, S1, S2, S3 = P0[b] - P0[a], P1[b] - P1[a], P2[b] - P2[a], P3[b] - P3[a]
    pos_y = vv * S0 + vr2 * S1 + rr * S2
    pos_n = vv * S1 + vr2 * S2 + rr * S3
    tot_y = vv * P0[m] + vr2 * P1[m] + rr * P2[m]
    tot_n = vv * P1[m] + vr2 * P2[m] + rr * P3[m]
    # sum |w| w = sum_{w >= 0} w^2 - sum_{w < 0} w^2 = 2 pos - total
    return -c * (2.0 * pos_y - tot_y), -c * (2.0 * pos_n - tot_n)


def hydro_forces(hull: Hull, cf: CrossFlow, u_r: float, v_r: float, r: float) -> tuple[float, float, float]:
    """n(nu_r) = C_RB(nu_r) nu_r + C_A(nu_r) nu_r + D(nu_r) nu_r as (X, Y, N), i.e. what the hull
    must overcome (Fossen 2021, Ch. 6: the 3-DOF C_RB at CO with x_g; C_A from M_A by the
    skew-symmetric parametrisation that the simulator's ``m2c`` implements, which keeps the Munk moment (Y_vdot - X_udot) u_r v_r; D
    linear + quadratic + cross-flow). Both C terms are skew-symmetric, so nu_r' n = nu_r' D nu_r >= 0."""
    m, xg = hull.mass, hull.x_g
    a11, a22 = -hull.X_udot, -hull.Y_vdot
    # Coriolis-centripetal (rigid body at CO, then added mass)
    X = -m * (v_r + xg * r) * r - a22 * v_r * r
    Y = m * u_r * r + a11 * u_r * r
    N = m * xg * u_r * r + (a22 - a11) * u_r * v_r
    # damping: linear + quadratic (Fossen's signs: derivatives <= 0) + cross-flow
    X -= (hull.X_u + hull.X_uu * abs(u_r)) * u_r
    Y -= (hull.Y_v + hull.Y_vv * abs(v_r)) * v_r
    N -= (hull.N_r + hull.N_rr * abs(r)) * r
    Yc, Nc = crossflow_drag(v_r, r, hull.length, cf)
    return X, Y - Yc, N - Nc


def wind_force(u: float, v: float, psi: float, wind: Wind) -> tuple[float, float, float]:
    """(X, Y, N) of the wind, `Wind`'s formula (zero when the wind speed is zero)."""
    if wind.speed == 0.0:
        return 0.0, 0.0, 0.0
    a = wind.direction - psi
    u_rw = u - wind.speed * math.cos(a)
    v_rw = v - wind.speed * math.sin(a)
    q = 0.5 * wind.rho_air * (u_rw * u_rw + v_rw * v_rw)
    g = -math.atan2(v_rw, u_rw)
    return (-wind.c_x * math.cos(g) * q * wind.area_frontal,
            wind.c_y * math.sin(g) * q * wind.area_lateral,
            wind.c_n * math.sin(2.0 * g) * q * wind.area_lateral * wind.length_oa)


# ----------------------------------------------------------------------------------------
# Plant
# ----------------------------------------------------------------------------------------
class MarinePlant:
    """The 3-DOF Otter-type USV (module docstring) as a plant: ``rhs(t, x, u) -> dx/dt``."""

    state_names = ("x", "y", "psi", "surge", "sway", "yaw_rate", "n_port", "n_stbd")
    input_names = ("n_port_cmd", "n_stbd_cmd")
    speed_state = "surge"   # simulate's stall rule reads the actual surge speed, not the command

    def __init__(self, params: MarineParams):
        self.params = params
        h = params.hull
        m11, m22, m23, m33 = h.mass_entries
        det = h.sway_yaw_det
        # M^{-1}: surge decoupled; the sway-yaw block inverted once
        self._i11 = 1.0 / m11
        self._i22, self._i23, self._i33 = m33 / det, -m23 / det, m22 / det
        self._a11, self._a22 = -h.X_udot, -h.Y_vdot
        c = params.current
        self._phase = c.phases()
        self._w = 2.0 * math.pi / c.period
        self.footprint_radius = params.radius
        self.safety_radius = params.inflation
        self._course = params.robust.observer   # issue 21: the guidance steers a virtual course chi
        self._o = 1 if self._course else 0      # offset of the hull states after chi
        if self._course:
            self.state_names = ("x", "y", "psi", "heading", "surge", "sway", "yaw_rate", "n_port", "n_stbd")
            self.input_names = ("n_port_cmd", "n_stbd_cmd", "course_rate_cmd")
            self.rhs = self._rhs_course

    # -- config (blfmpc.plants.PLANTS["marine"]: section ``marine``, parsed by marine_params) --
    @classmethod
    def from_config(cls, params: "MarineParams | Mapping") -> "MarinePlant":
        """The plant of the validated ``marine`` section (`MarineParams`, or the mapping
        `marine_params` validates)."""
        return cls(params if isinstance(params, MarineParams) else marine_params(params))

    @classmethod
    def inner_loop(cls, params: "MarineParams | Mapping") -> "MarineInnerLoop":
        return MarineInnerLoop(params if isinstance(params, MarineParams) else marine_params(params))

    # -- environment ---------------------------------------------------------------------
    def current(self, t: float) -> tuple[float, float, float, float]:
        """(V_c, beta_c, dV_c/dt, dbeta_c/dt) at time t (m/s, rad, m/s^2, rad/s)."""
        c = self.params.current
        if c.speed_amplitude == 0.0 and c.direction_amplitude == 0.0:
            return c.speed, c.direction, 0.0, 0.0
        s1, s2 = self._w * t + self._phase[0], self._w * t + self._phase[1]
        return (c.speed + c.speed_amplitude * math.sin(s1), c.direction + c.direction_amplitude * math.sin(s2),
                c.speed_amplitude * self._w * math.cos(s1), c.direction_amplitude * self._w * math.cos(s2))

    # -- Plant protocol -------------------------------------------------------------------
    def initial_state(self, start: tuple[float, float, float]) -> np.ndarray:
        """At rest at World.start = (x, y, psi), shafts stopped (with the observer on: the
        virtual course chi starts on the hull's heading)."""
        x0, y0, psi0 = (float(v) for v in start)
        if self._course:
            return np.array([x0, y0, psi0, psi0, 0.0, 0.0, 0.0, 0.0, 0.0])
        return np.array([x0, y0, psi0, 0.0, 0.0, 0.0, 0.0, 0.0])

    def _rhs_course(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dx/dt with the virtual course (robust.observer): chi_dot = course_rate_cmd (the
        guidance's omega, the unicycle of Eq. 1 for the course), the hull as `rhs`."""
        _, _, _, psi, su, sv, r, n1, n2 = x.tolist()
        c1, c2, w = u.tolist()
        dx, dy, dpsi, du, dv, dr, dn1, dn2 = self._deriv(t, psi, su, sv, r, n1, n2, c1, c2)
        return np.array([dx, dy, w, dpsi, du, dv, dr, dn1, dn2])

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dx/dt: eta_dot = J(psi) nu; nu_dot = nu_c_dot + M^{-1} (tau + tau_wind - n(nu_r));
        n_dot = (sat(DZ(n_cmd)) - n) / T_n."""
        _, _, psi, su, sv, r, n1, n2 = x.tolist()
        c1, c2 = u.tolist()
        return np.array(self._deriv(t, psi, su, sv, r, n1, n2, c1, c2))

    def _deriv(self, t: float, psi: float, su: float, sv: float, r: float, n1: float, n2: float,
               c1: float, c2: float) -> tuple:
        """dx/dt as a tuple (`rhs`'s formulas) from the scalars of the state and inputs."""
        p = self.params
        pr = p.propeller
        cp, sp = math.cos(psi), math.sin(psi)
        # current in the body frame and its time derivative (beta' - r rotation + dV)
        Vc, bc, dV, db = self.current(t)
        if Vc == 0.0 and dV == 0.0:
            uc = vc = duc = dvc = 0.0
        else:
            ca, sa = math.cos(bc - psi), math.sin(bc - psi)
            uc, vc = Vc * ca, Vc * sa
            duc = dV * ca - vc * (db - r)
            dvc = dV * sa + uc * (db - r)
        ur, vr = su - uc, sv - vc
        # propulsion: thrust from the actual shaft speeds (kept inside the limits by the lag)
        T1 = thrust(n1, pr.k_forward, pr.k_reverse)
        T2 = thrust(n2, pr.k_forward, pr.k_reverse)
        X, Y, N = hydro_forces(p.hull, p.crossflow, ur, vr, r)
        Xw, Yw, Nw = wind_force(su, sv, psi, p.wind)
        FX = T1 + T2 + Xw - X
        FY = Yw - Y
        FN = pr.y * (T2 - T1) + Nw - N
        du = duc + self._i11 * FX
        dv = dvc + self._i22 * FY + self._i23 * FN
        dr = self._i23 * FY + self._i33 * FN
        Tn = pr.time_constant
        dn1 = (shaft_reference(c1, p.deadzone, pr) - n1) / Tn
        dn2 = (shaft_reference(c2, p.deadzone, pr) - n2) / Tn
        return (su * cp - sv * sp, su * sp + sv * cp, r, du, dv, dr, dn1, dn2)

    # -- diagnostics ------------------------------------------------------------------------
    def kinetic_energy(self, x: np.ndarray) -> float:
        """0.5 nu' M nu (J) of the hull (rigid body + added mass)."""
        nu = np.asarray(x, float)[3 + self._o:6 + self._o]
        return float(0.5 * nu @ self.params.hull.mass_matrix() @ nu)

    def usage_metrics(self, data: Mapping, dt: float) -> dict:
        """Actuator usage of a run (``blfmpc.sim.metrics.run_metrics`` adds it), from the trajectory's
        shaft speeds and commands, each row's values held over its step [t_k, t_k + dt) (the last
        row's input is never applied): thrust_port_Ns / thrust_stbd_Ns = int |T| dt (N s) with
        T = k n|n| of the actual shaft speed; time_saturated_s = seconds during which either
        shaft-speed command sits at its limit n_min or n_max (the allocation cut the demand);
        max_abs_sway / max_abs_yaw_rate = largest |sway speed| (m/s) / |yaw rate| (rad/s) the hull reached."""
        pr = self.params.propeller
        out = {}
        for side in ("port", "stbd"):
            n = np.asarray(data[f"n_{side}"], float)[:-1]
            T = np.where(n >= 0.0, pr.k_forward, pr.k_reverse) * n * n
            out[f"thrust_{side}_Ns"] = float(np.sum(T) * dt)
        cmd = np.column_stack([np.asarray(data["n_port_cmd"], float), np.asarray(data["n_stbd_cmd"], float)])[:-1]
        tol = 1e-9 * max(pr.n_max, -pr.n_min)
        at = (cmd >= pr.n_max - tol) | (cmd <= pr.n_min + tol)
        out["time_saturated_s"] = float(np.count_nonzero(at.any(axis=1)) * dt)
        out["max_abs_sway"] = float(np.max(np.abs(np.asarray(data["sway"], float))))
        out["max_abs_yaw_rate"] = float(np.max(np.abs(np.asarray(data["yaw_rate"], float))))
        return out

    def thrusts(self, x: np.ndarray) -> tuple[float, float]:
        """(T_port, T_stbd) in N at state x."""
        pr = self.params.propeller
        o = self._o
        return thrust(float(x[6 + o]), pr.k_forward, pr.k_reverse), thrust(float(x[7 + o]), pr.k_forward, pr.k_reverse)


def allocate(tau_X: float, tau_N: float, pr: Propellers, priority: str) -> tuple[float, float, bool]:
    """Control allocation for two fixed propellers at y = +-l: tau_X = T_p + T_s,
    tau_N = l (T_s - T_p), so T_s = (tau_X + tau_N / l) / 2, T_p = (tau_X - tau_N / l) / 2, and
    n = k^{-1}(T) per propeller. Returns (n_port, n_stbd, limited) in rad/s.

    Each thrust is bounded, T in [T_min, T_max] = [-k_reverse n_min^2, k_forward n_max^2], so
    not every (tau_X, tau_N) is reachable. ``priority`` says what gives way:
    ``surge_priority``: tau_X is clipped to [2 T_min, 2 T_max], then tau_N to the range that
    tau_X leaves (braking and speed are kept while turning hard);
    ``yaw_priority``: |tau_N| is clipped to l (T_max - T_min), then tau_X to what tau_N leaves;
    ``independent``: each shaft speed is clipped on its own (otter.py's way; with unequal forward
    and reverse thrust a hard turn then also pushes the hull forward).
    ``limited`` is True when the demand was changed."""
    l = pr.y
    t_min = -pr.k_reverse * pr.n_min * pr.n_min
    t_max = pr.k_forward * pr.n_max * pr.n_max
    X, N = tau_X, tau_N
    if priority == "surge_priority":
        X = saturate(X, 2.0 * t_min, 2.0 * t_max)
        q = N / l
        q_ok = saturate(q, max(2.0 * t_min - X, X - 2.0 * t_max), min(2.0 * t_max - X, X - 2.0 * t_min))
        if q_ok != q:
            N = q_ok * l
    elif priority == "yaw_priority":
        q = N / l
        q_ok = saturate(q, -(t_max - t_min), t_max - t_min)
        if q_ok != q:
            N = q_ok * l
        X = saturate(X, 2.0 * t_min + abs(q_ok), 2.0 * t_max - abs(q_ok))
    T_s = 0.5 * (X + N / l)
    T_p = 0.5 * (X - N / l)
    n_p = thrust_inverse(T_p, pr.k_forward, pr.k_reverse)
    n_s = thrust_inverse(T_s, pr.k_forward, pr.k_reverse)
    cp, cs = saturate(n_p, pr.n_min, pr.n_max), saturate(n_s, pr.n_min, pr.n_max)
    limited = X != tau_X or N != tau_N or cp != n_p or cs != n_s
    return cp, cs, limited


# ----------------------------------------------------------------------------------------
# Inner loop: (v, omega) -> (n_port_cmd, n_stbd_cmd)
# ----------------------------------------------------------------------------------------
class MarineInnerLoop:
    """Surge-speed and yaw-rate tracking with model-based feed-forward, PI feedback and control
    allocation.

    1. Desired accelerations from PI on the errors e_u = v_cmd - u, e_r = omega_cmd - r:
       a_u = k_pu e_u + k_iu int e_u, a_r = k_pr e_r + k_ir int e_r, with k_p = 2 zeta omega,
       k_i = omega^2 (`InnerLoopGains`).
    2. Feed-forward from the still-water model (the current is not measured): with
       M nu_dot = (tau_X, 0, tau_N) - n(nu) and n of `hydro_forces` at the measured nu,
       tau_X = m11 a_u + n_X and tau_N = n_N + (a_r - i_rv (-n_Y)) / i_rr, where i_rv, i_rr are
       the yaw row of M^{-1}. In still water without actuator limits this makes the surge and
       yaw-rate errors obey exactly e_ddot + k_p e_dot + k_i e = 0 (integral state z: z_dot = e),
       whatever the speed, i.e. pole placement holds at cruise (0.5 m/s) and everywhere else.
       The integral terms absorb the current, the neglected shaft lag and the dead zone.
    3. Allocation (`allocate`): tau_X = T_p + T_s, tau_N = l (T_s - T_p) -> T_s, T_p;
       n = k^{-1}(T) (forward or reverse coefficient); an unreachable demand is cut back with
       surge or yaw priority (config). With anti-windup the integrators hold while the demand
       is cut back.

    Gains (conf/config.yaml, ``marine.inner_loop``): omega_u = 2 rad/s, omega_r = 3 rad/s,
    zeta = 1. Because step 2 cancels the modelled dynamics, the closed-loop poles are where they
    are placed at every speed, including cruise (0.5 m/s); the choice is then bounded by what
    the model leaves out and by the actuators: faster than the open-loop poles |X_u|/m11 =
    0.91 rad/s and |N_r|/m33 = 1.0 rad/s, at least 3x slower than the neglected shaft lag
    (1/T_n = 10 rad/s, ~11 and ~17 degrees of phase lost at omega_u and omega_r), critically
    damped (no overshoot of the commanded speed), and small enough that a 0.2 rad/s yaw-rate
    step (k_pr e = 1.2 rad/s^2, about 50 N m) stays near the 52.7 N m a pure turn can get
    (both propellers at the reverse limit's thrust, 66.7 N, on 0.395 m).
    """

    def __init__(self, params: MarineParams):
        self.params = params
        g = params.inner_loop
        self.k_pu, self.k_iu = 2.0 * g.zeta_u * g.omega_u, g.omega_u ** 2
        self.k_pr, self.k_ir = 2.0 * g.zeta_r * g.omega_r, g.omega_r ** 2
        m11, m22, m23, m33 = params.hull.mass_entries
        det = params.hull.sway_yaw_det
        self._m11 = m11
        self._i_rv, self._i_rr = -m23 / det, m22 / det
        rb = params.robust
        self.observer = CurrentObserver(params) if rb.observer else None
        self._dzi = rb.deadzone_inverse
        self.reset()

    def reset(self) -> None:
        self._z_u = 0.0
        self._z_r = 0.0
        self._t_prev: float | None = None
        if self.observer is not None:
            self.observer.reset()

    def inputs(self, t: float, x: np.ndarray, command: tuple[float, float]) -> np.ndarray:
        """(n_port_cmd, n_stbd_cmd) in rad/s for the guidance command (v, omega); with the
        observer on, (n_port_cmd, n_stbd_cmd, course_rate_cmd) (`_course_command`)."""
        if self.observer is not None:
            return self._course_command(t, x, command)
        _, _, _, su, sv, r, _, _ = x.tolist()
        v_cmd, w_cmd = float(command[0]), float(command[1])
        return np.array(self._track(t, su, sv, r, v_cmd, w_cmd))

    def _course_command(self, t: float, x: np.ndarray, command) -> np.ndarray:
        """Issue 21, robust.observer: the guidance's (v, omega) drive a virtual unicycle whose
        heading is the course chi (the plant's ``psi``), i.e. the guided velocity over ground
        v_g = v (cos chi, sin chi). With the observer's current estimate V_c^, the hull is commanded
        the velocity through the water w = v_g - V_c^: its heading is pulled to
        psi_d = atan2(w) by r_cmd = omega + k_psi wrap(psi_d - psi) (psi_d = psi when |w| < 1e-6),
        and its surge over ground to the projection of v_g on its heading,
        u_cmd = v_g . (cos psi, sin psi) (= |w| + the current's surge component once psi = psi_d);
        then `_track`. Near P_T (v -> 0) this heads the hull into the current at its speed:
        it holds position instead of being held off (the stand-off of the plain method)."""
        _, _, chi, psi, su, sv, r, n1, n2 = x.tolist()
        v_cmd, w_cmd = float(command[0]), float(command[1])
        dt = 0.0 if self._t_prev is None else max(0.0, t - self._t_prev)
        cx, cy = self.observer.update(dt, psi, su, sv, r, n1, n2)
        gx, gy = v_cmd * math.cos(chi), v_cmd * math.sin(chi)
        wx, wy = gx - cx, gy - cy
        psi_d = math.atan2(wy, wx) if math.hypot(wx, wy) > 1e-6 else psi
        if self.params.robust.reverse_hold:   # issue 21: bow or stern first, whichever is nearer
            psi_d = hold_heading(psi_d, psi)
        err = math.remainder(psi_d - psi, 2.0 * math.pi)
        r_cmd = w_cmd + self.params.robust.heading_gain * err
        u_cmd = gx * math.cos(psi) + gy * math.sin(psi)
        cp, cs = self._track(t, su, sv, r, u_cmd, r_cmd)
        return np.array([cp, cs, w_cmd])

    def _track(self, t: float, su: float, sv: float, r: float, v_cmd: float, w_cmd: float) -> tuple[float, float]:
        """Steps 1-3 of the class docstring for the surge-speed and yaw-rate references (v_cmd, w_cmd)."""
        p = self.params
        pr = p.propeller
        dt = 0.0 if self._t_prev is None else max(0.0, t - self._t_prev)
        self._t_prev = t
        e_u, e_r = v_cmd - su, w_cmd - r
        z_u, z_r = self._z_u + e_u * dt, self._z_r + e_r * dt
        a_u = self.k_pu * e_u + self.k_iu * z_u
        a_r = self.k_pr * e_r + self.k_ir * z_r
        nX, nY, nN = hydro_forces(p.hull, p.crossflow, su, sv, r)
        tau_X = self._m11 * a_u + nX
        tau_N = nN + (a_r + self._i_rv * nY) / self._i_rr
        cp, cs, limited = allocate(tau_X, tau_N, pr, p.inner_loop.allocation)
        if not (p.inner_loop.anti_windup and limited):
            self._z_u, self._z_r = z_u, z_r
        if self._dzi:   # issue 21, robust.deadzone_inverse: the shaft then sees DZ(DZ^-1(n)) = n
            cp, cs = dead_zone_inverse(cp, p.deadzone), dead_zone_inverse(cs, p.deadzone)
        return cp, cs


class CurrentObserver:
    """Issue 21, beyond the paper: an extended state observer (Han 2009, *IEEE Trans. Ind.
    Electron.* 56(3), "From PID to active disturbance rejection control": the unknown input
    appended to the model as a state and estimated from the output) for the current.

    Model: the hull's velocity through the water obeys the still-water equations exactly,
    nu_r_dot = M^-1 (tau - n(nu_r)) (Fossen 2021, Ch. 10, relative-velocity form for an
    irrotational current), with tau from the measured shaft speeds; the measured velocity over
    ground (surge, sway) is y = nu_r + R(psi)' V_c, and the extended state is the inertial current
    V_c (constant, V_c_dot = 0). Observer (discrete, forward Euler at the inner loop's step):

        nu_r^ <- nu_r^ + dt M^-1 (tau - n(nu_r^))          (the model, no output injection)
        V_c^  <- V_c^ + dt l R(psi) (y - nu_r^ - R(psi)' V_c^),

    started at rest (nu_r^ = V_c^ = 0). Error dynamics on a straight run (r = 0) in the linear
    surge channel (X_uu = 0, the Otter's), e1 = u_r - u_r^, e2 = V_c - V_c^ along the course:
    e1_dot = -a e1 with a = -X_u / m11 (0.907 1/s), e2_dot = -l (e1 + e2): the poles are -a and
    -l, and from e1(0) = -V_c, e2(0) = V_c (a hull at rest over ground in a moving stream)

        e2(t) / V_c = e^{-l t} + l (e^{-a t} - e^{-l t}) / (l - a)      (l != a).

    Whatever the observer gain, the estimate cannot converge faster than the hull's own damping
    (a larger output injection into nu_r^ only slows the slow pole: det = a l), so nu_r^ is
    propagated without one. Model errors (a dead zone the model does not know, wind) enter as
    an equivalent current: the estimate is the lumped disturbance seen as a current."""

    def __init__(self, params: MarineParams):
        self.params = params
        h = params.hull
        m11, m22, m23, m33 = h.mass_entries
        det = h.sway_yaw_det
        self._i11 = 1.0 / m11
        self._i22, self._i23 = m33 / det, -m23 / det
        self.gain = params.robust.observer_gain
        self.reset()

    def reset(self) -> None:
        self.u_r = self.v_r = 0.0     # m/s, estimated through-water surge and sway
        self.c_x = self.c_y = 0.0     # m/s, estimated current (inertial frame)

    def update(self, dt: float, psi: float, su: float, sv: float, r: float, n1: float, n2: float) -> tuple[float, float]:
        """One observer step over dt (s) from the measured heading psi, velocity over ground
        (su, sv), yaw rate r and shaft speeds (n1, n2); returns the current estimate (c_x, c_y)."""
        p = self.params
        pr = p.propeller
        cp, sp = math.cos(psi), math.sin(psi)
        cx, cy = self.c_x, self.c_y
        ex = su - self.u_r - (cp * cx + sp * cy)
        ey = sv - self.v_r - (-sp * cx + cp * cy)
        T1 = thrust(n1, pr.k_forward, pr.k_reverse)
        T2 = thrust(n2, pr.k_forward, pr.k_reverse)
        X, Y, N = hydro_forces(p.hull, p.crossflow, self.u_r, self.v_r, r)
        FN = pr.y * (T2 - T1) - N
        self.u_r += dt * self._i11 * (T1 + T2 - X)
        self.v_r += dt * (self._i22 * -Y + self._i23 * FN)
        g = dt * self.gain
        self.c_x = cx + g * (cp * ex - sp * ey)
        self.c_y = cy + g * (sp * ex + cp * ey)
        return self.c_x, self.c_y


def build_marine(section: Mapping) -> tuple[MarinePlant, MarineInnerLoop]:
    """The plant and its inner loop from the config's ``marine`` section."""
    params = marine_params(section)
    return MarinePlant(params), MarineInnerLoop(params)
