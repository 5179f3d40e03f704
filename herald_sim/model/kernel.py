"""
The compiled model kernel: every equation of the model and of a run, written once.

Everything the equations of motion compute, and everything a run does per step, is
here, compiled with numba (``herald_sim.model.jit``): the restoring arm and the depth of
the hull force (MODEL.md §3.5), the water on G deck (eqs. 15, 16 and the exact box,
§3.6), the right-hand side with every option (§2, §3), the RK4 and (1,1) Pade steps
(§7), the rudder servo, the ingress phases and latch (§4.1), the stop at the stop angle
with the state interpolated to the crossing, and whole runs of many cases for the batch
driver.  ``Simulator`` (one step per call), the batch driver (whole runs) and the
Python-facing functions of ``hydrostatics``, ``deck_water``, ``box_deck`` and
``dynamics`` all call these functions: there is no second copy of an equation.

One module on purpose: numba's cache of a function is invalidated only when the file
that defines it changes, and the globals it reads are frozen into the cache.  So every
compiled function, and every constant a compiled function reads, is defined in this
file; other modules import the constants from here.

One right-hand side per option set: the functions that read the model's options
(``optioned``: the water lever, the right-hand side, the steps, the ingress latch and the
run loops) read them as constants, and ``specialised(codes)`` returns copies of them
compiled for one option set, at their first call; the hot loop then carries no option
branch.  Everything else is compiled once.

Data layout (all float64 arrays C-contiguous, the option codes int64):

* state ``y``: ``STATE_NAMES`` (u, v, r, phi, p, psi, x0, y0, m_w, delta), SI;
* model parameters ``p`` (``P_*``) and option codes ``c`` (``C_*``), packed once per
  configuration by ``dynamics.model_parameters``;
* case ``k`` (``K_*``): step, stop angle, end time, integrator;
* run record ``run`` (``R_*``): the state, time, step count, capsize, ingress latch and
  the inputs in force, updated in place by ``advance``;
* ingress phases (``PH_*`` columns, one row per phase; NaN for a null duration or stop
  fraction), timeline commands (``CM_*`` columns: the tick at which a command acts and
  its rudder and throttle, NaN when unchanged).

Operation order and guards are those of the pure-Python model this replaced (its
outputs are kept in test/data/baseline_issue11.json); no ``fastmath``, so the results
do not depend on the driver, the chunking of a batch or the number of threads.
"""

import math
import threading
import types
from typing import Any, Callable, cast, Dict, NamedTuple, Sequence, Tuple, TypeVar, Union

from herald_sim.model.integrators import INTEGRATORS
from herald_sim.model.jit import compiled, compiled_parallel, prange
import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]
Codes = npt.NDArray[np.int64]
F = TypeVar('F', bound=Callable[..., Any])

# ------------------------------------------------------------------------ layouts

STATE_NAMES = ('u', 'v', 'r', 'phi', 'p', 'psi', 'x0', 'y0', 'm_w', 'delta')
STATE_UNITS = ('m/s', 'm/s', 'rad/s', 'rad', 'rad/s', 'rad', 'm', 'm', 'kg', 'rad')
U, V, R, PHI, P, PSI, X0, Y0, MW, DELTA = range(len(STATE_NAMES))
N_STATE = len(STATE_NAMES)
N_LOADS = 8
"""roll: water, turning, restoring, rudder, damping; sway lift; yaw; surge propulsion."""

PARAMETERS = (
    'length_m', 'q_force', 'q_moment', 'mass_kg', 'mass_x_kg', 'mass_y_kg',
    'inverse_11', 'inverse_12', 'inverse_22', 'x_a_m', 'resistance_coeff', 'full_thrust_n',
    'ingress_drag', 'y_beta', 'y_r', 'y_beta_beta', 'y_beta_r', 'y_r_r', 'n_beta', 'n_r',
    'n_r_r', 'n_beta_beta_r', 'n_beta_r_r', 'n_phi', 'kappa_beta', 'kappa_r',
    'heel_cap_deg', 'og_m', 'draught_m', 'breadth_m', 'breadth_cubed_m3', 'hh_over_de',
    'gm_m', 'weight_n', 'roll_damping', 'roll_inertia', 'rudder_q', 'rudder_x', 'rudder_y',
    'rudder_n', 'rudder_k', 'rudder_l_m', 'gamma_r', 'rudder_max_rad', 'rudder_rate_rad_s',
    'rudder_tau_s', 'current_north_m_s', 'current_east_m_s', 'water_density', 'gravity',
    'tan_trim', 'g_g_m', 'deck_length_m', 'yaw_inertia', 'water_depth_m',
    'displacement_volume_m3', 'squat_trim_share', 'opening_weir_factor',
    'water_gyration_sq_m2')
"""Model parameters ``p``, in SI; ``dynamics.model_parameters`` says what each is."""
(P_LENGTH, P_Q_FORCE, P_Q_MOMENT, P_MASS, P_MASS_X, P_MASS_Y, P_INV_11, P_INV_12,
 P_INV_22, P_X_A, P_RESISTANCE, P_FULL_THRUST, P_INGRESS_DRAG, P_Y_BETA, P_Y_R, P_Y_BB,
 P_Y_BR, P_Y_RR, P_N_BETA, P_N_R, P_N_RR, P_N_BBR, P_N_BRR, P_N_PHI, P_KAPPA_BETA,
 P_KAPPA_R, P_HEEL_CAP_DEG, P_OG, P_DRAUGHT, P_BREADTH, P_BREADTH_CUBED, P_HH_OVER_DE,
 P_GM, P_WEIGHT, P_ROLL_DAMPING, P_ROLL_INERTIA, P_RUDDER_Q, P_RUDDER_X, P_RUDDER_Y,
 P_RUDDER_N, P_RUDDER_K, P_RUDDER_L, P_GAMMA_R, P_RUDDER_MAX, P_RUDDER_RATE, P_RUDDER_TAU,
 P_CURRENT_NORTH, P_CURRENT_EAST, P_WATER_DENSITY, P_GRAVITY, P_TAN_TRIM, P_G_G,
 P_DECK_LENGTH, P_YAW_INERTIA, P_WATER_DEPTH, P_DISPLACEMENT_VOLUME, P_SQUAT_TRIM_SHARE,
 P_OPENING_WEIR, P_WATER_GYRATION_SQ) = range(len(PARAMETERS))
N_PARAMETERS = len(PARAMETERS)

OPTION_CODES = ('water_formula', 'cosphi_in_kw', 'gz_curve', 'turning_force',
                'heel_coupling', 'rudder_inflow', 'xa_centripetal_terms',
                'resistance_speed', 'ingress_latch_speed', 'freeze_turning', 'squat_ingress',
                'squat_trim', 'squat_x_a', 'water_roll_inertia')
"""Option codes ``c``: the choices below as integers, the flags as 0 or 1."""
(C_WATER, C_COSPHI, C_GZ, C_TURNING, C_COUPLING, C_RUDDER_INFLOW, C_XA_TERMS,
 C_RESISTANCE_SPEED, C_LATCH_SPEED, C_FREEZE_TURNING, C_SQUAT_INGRESS, C_SQUAT_TRIM,
 C_SQUAT_X_A, C_WATER_ROLL_INERTIA) = range(len(OPTION_CODES))
N_CODES = len(OPTION_CODES)
OPTION_CONSTANTS = tuple(name.upper() for name in OPTION_CODES)
"""The names under which an option set's functions read its codes (``specialised``)."""
(WATER_FORMULA, COSPHI_IN_KW, GZ_CURVE, TURNING_FORCE, HEEL_COUPLING, RUDDER_INFLOW,
 XA_CENTRIPETAL_TERMS, RESISTANCE_SPEED, INGRESS_LATCH_SPEED, FREEZE_TURNING, SQUAT_INGRESS,
 SQUAT_TRIM, SQUAT_X_A, WATER_ROLL_INERTIA) = (0,) * N_CODES
"""Placeholders: each option set's copy of the ``optioned`` functions binds its own."""

CHOICE_CODES = {
    'water_formula': {'eq16': 0, 'eq15': 1, 'box': 2},
    'gz_curve': {'smooth': 0, 'linear': 1},
    'turning_force': {'lift': 0, 'steady': 1, 'full': 2},
    'heel_coupling': {'clip': 0, 'linear': 1, 'cap': 2},
    'resistance_speed': {'V': 0, 'u': 1},
    'ingress_latch_speed': {'V': 0, 'u': 1},
}
"""The integer code of each choice of a ``ModelOptions`` choice field."""
WATER_EQ16, WATER_EQ15, WATER_BOX = (CHOICE_CODES['water_formula'][name]
                                     for name in ('eq16', 'eq15', 'box'))
GZ_SMOOTH = CHOICE_CODES['gz_curve']['smooth']
TURNING_STEADY, TURNING_FULL = (CHOICE_CODES['turning_force'][name]
                                for name in ('steady', 'full'))
COUPLING_LINEAR, COUPLING_CAP = (CHOICE_CODES['heel_coupling'][name]
                                 for name in ('linear', 'cap'))
SPEED_U = CHOICE_CODES['resistance_speed']['u']
INTEGRATOR_CODES = {name: code for code, name in enumerate(INTEGRATORS)}
RK4 = 0
"""The code of 'rk4' (a literal: compiled code keeps the value it was cached with)."""

CASE = ('dt_s', 'stop_heel_rad', 't_end_s', 'integrator')
K_DT, K_STOP_HEEL, K_T_END, K_INTEGRATOR = range(len(CASE))
N_CASE = len(CASE)

RUN = STATE_NAMES + ('time_s', 'steps', 'capsized', 'capsize_time_s', 'ingress_stop_s',
                     'rudder_cmd_rad', 'throttle', 'ingress_kg_s', 'phase',
                     'reference_speed_m_s', 'ingress_on')
"""The run record: NaN for a capsize or ingress stop that has not happened."""
(R_TIME, R_STEPS, R_CAPSIZED, R_CAPSIZE_TIME, R_INGRESS_STOP, R_RUDDER_CMD, R_THROTTLE,
 R_INGRESS, R_PHASE, R_REFERENCE_SPEED, R_INGRESS_ON) = range(N_STATE, len(RUN))
N_RUN = len(RUN)

PHASE_COLUMNS = ('rate_kg_s', 'start_s', 'duration_s', 'stop_speed_fraction')
PH_RATE, PH_START, PH_DURATION, PH_STOP_FRACTION = range(len(PHASE_COLUMNS))
COMMAND_COLUMNS = ('tick', 'rudder_rad', 'throttle')
CM_TICK, CM_RUDDER, CM_THROTTLE = range(len(COMMAND_COLUMNS))

OUTCOME = ('status', 'samples', 'capsized', 'capsize_time_s', 'ingress_stop_s',
           'initial_heading_rad') + STATE_NAMES
"""A whole run's outcome: status, samples recorded, the end state (the last sample)
and the heading at the start."""
O_STATUS, O_SAMPLES, O_CAPSIZED, O_CAPSIZE_TIME, O_INGRESS_STOP, O_PSI0 = range(6)
O_STATE = 6
N_OUTCOME = len(OUTCOME)
OK, NON_FINITE, OVERFLOW = 0.0, 1.0, 2.0
"""Statuses: ran to its end; stopped at a non-finite state; more samples than the
buffers hold (a sizing error of the caller)."""

# Work rows of the integrators (each N_STATE wide).
W_K1, W_K2, W_K3, W_K4, W_TMP, W_INCREMENT, W_NEW, W_LOADS = range(8)
W_JACOBIAN = 8
W_MATRIX = W_JACOBIAN + N_STATE
WORK_ROWS = W_MATRIX + N_STATE

# ---------------------------------------------------------------------- constants

TIME_TOLERANCE_S = 1e-6
"""Two times closer than this are the same instant: timeline entries, ingress phase starts
and ends, the end time.  Far below any step, far above the rounding of step sums."""
MIN_SPEED_M_S = 0.5
"""Speed floor of the nondimensionalisation (MODEL.md §7 guards)."""
MAX_DRIFT_RAD = 0.5 * math.pi
MIN_RUDDER_INFLOW_M_S = 0.1
SMOOTH_KNEE_RAD = math.radians(25.0)
LINEAR_KNEE_RAD = math.radians(30.0)
VANISHING_ANGLE_RAD = math.radians(57.0)
SMOOTH_SPAN_RAD = VANISHING_ANGLE_RAD - SMOOTH_KNEE_RAD
SMOOTH_SPAN_SQUARED = SMOOTH_SPAN_RAD ** 2
MAX_WATER_HEEL_RAD = math.radians(85.0)
"""The wedge formulas are valid for 0 < |phi| < 90 deg; beyond 85 deg they are held."""
WEDGE_SHAPES = {
    # formula: (centroid coefficient k, volume factor n); a = (n V tan(a)/tan^2 phi)^(1/3)
    'eq16': (4.0 ** (1.0 / 3.0) / 3.0, 4.0),   # printed 0.529: V = abc/4, centroid a/3
    'eq15': (6.0 ** (1.0 / 3.0) / 4.0, 6.0),   # printed 0.454: tetrahedron, centroid a/4
}
EQ16_K, EQ16_N = WEDGE_SHAPES['eq16']
EQ15_K, EQ15_N = WEDGE_SHAPES['eq15']
BOX_NEWTON_MAX_ITER = 50
ICORELS_BOW_SQUAT = 2.4
"""ICORELS (1980) bow squat S_b = 2.4 (displacement volume / L^2) F_nh^2 / sqrt(1 - F_nh^2),
as PIANC (1997, Approach channels: a guide for design) quotes it."""
MAX_DEPTH_FROUDE = 0.9
"""F_nh = V / sqrt(g h) is held below this: the formula diverges at 1 (critical speed)."""
WEIR_DISCHARGE_COEFF = 0.611
"""Sharp-crested weir, Q = C_d (2/3) b sqrt(2 g) H^(3/2), C_d = 0.611: Rehbock's leading
term (any hydraulics textbook, e.g. Henderson 1966, Open channel flow, §6.2)."""
JACOBIAN_SCALE = (1.0, 0.1, 1e-3, 1e-3, 1e-3, 1e-2, 1.0, 1.0, 1e3, 1e-3)
"""Per-state floors of the finite-difference steps of the Pade Jacobian."""


_TEMPLATES: Dict[str, Callable[..., Any]] = {}
"""The functions that read the option set, by name, in definition order."""
INLINED = frozenset({'update_ingress', 'rhs', 'rk4_step', 'advance'})
"""Those of the per-step path, inlined into their compiled callers (``compiled(inline=
True)``): a run's loop then calls no function per step (a fifth more steps a second)."""


def optioned(func: F) -> F:
    """
    Register a function that reads the option set, to be compiled per option set.

    The module's name is left to a stub that says to use ``specialised(codes)``; the
    function itself is copied and compiled for each option set used.
    """
    _TEMPLATES[func.__name__] = func

    def unspecialised(*args: Any, **kwargs: Any) -> Any:
        raise TypeError(f'kernel.{func.__name__} reads the option set: call '
                        f'kernel.specialised(codes).{func.__name__}')
    return cast(F, unspecialised)


# ------------------------------------------------------------ hydrostatics (§3.5)

@compiled
def gz_arm(heel_rad: float, gm_m: float, curve: int) -> float:
    """
    Return the righting arm GZ in metres (odd in heel); ``curve`` is a gz_curve code.

    'smooth' (C1): GM*a up to 25 deg, then the parabola GM(a25 + x) - c x^2 that peaks
    at 34 deg and vanishes at 57 deg.  'linear': GM*a up to 30 deg, then a straight line
    to zero at 57 deg (and negative beyond).
    """
    a = abs(heel_rad)
    if curve == GZ_SMOOTH:
        if a <= SMOOTH_KNEE_RAD:
            arm = gm_m * a
        else:
            c = gm_m * (SMOOTH_KNEE_RAD + SMOOTH_SPAN_RAD) / SMOOTH_SPAN_SQUARED
            x = a - SMOOTH_KNEE_RAD
            arm = gm_m * (SMOOTH_KNEE_RAD + x) - c * x * x
    elif a <= LINEAR_KNEE_RAD:
        arm = gm_m * a
    else:
        peak = gm_m * LINEAR_KNEE_RAD
        arm = peak * (VANISHING_ANGLE_RAD - a) / (VANISHING_ANGLE_RAD - LINEAR_KNEE_RAD)
    return math.copysign(arm, heel_rad)


@compiled
def force_depth(heel_rad: float, og_m: float, draught_m: float, breadth_m: float,
                hh_over_de: float) -> float:
    """Return Z_h, eq. (14): OG cos|phi| + (H_h/d_e)(d cos|phi| + (B/2) sin|phi|)."""
    c = math.cos(heel_rad)
    s = abs(math.sin(heel_rad))
    return og_m * c + hh_over_de * (draught_m * c + 0.5 * breadth_m * s)


# ------------------------------------------------------------- deck water (§3.6)

@compiled
def wedge_lever(volume_m3: float, heel_rad: float, breadth_m: float, breadth_cubed_m3: float,
                tan_trim: float, g_g_m: float, formula: int, cosphi: int) -> float:
    """
    Return the heeling lever (m) of eq. (16) or (15) with the small-heel regime.

    lever = cos(phi) [B/2 - k (V tan(alpha)/tan^2 phi)^(1/3) (1 - tan^2 phi) - G_g tan phi]
    for |phi| >= phi_t, tan(phi_t) = sqrt(n V tan(alpha) / B^3), and lever(phi_t)
    tan|phi| / tan(phi_t) below it; sign(phi) lever(|phi|).  ``breadth_cubed_m3`` is B^3.
    """
    if volume_m3 <= 0.0 or heel_rad == 0.0:
        return 0.0
    if formula == WATER_EQ15:
        k, n = EQ15_K, EQ15_N
    else:
        k, n = EQ16_K, EQ16_N
    spread = volume_m3 * tan_trim
    tan_t = math.sqrt(n * spread / breadth_cubed_m3)
    tan_heel = math.tan(min(abs(heel_rad), MAX_WATER_HEEL_RAD))
    tan_eval = max(tan_heel, tan_t)
    tan2 = tan_eval * tan_eval
    if tan2 == 0.0:  # a heel whose square underflows (< 1e-154 rad): upright, 0/0 below
        return 0.0
    lever = 0.5 * breadth_m - k * (spread / tan2) ** (1.0 / 3.0) * (1.0 - tan2)
    lever -= g_g_m * tan_eval
    if cosphi:
        lever /= math.sqrt(1.0 + tan2)
    if tan_heel < tan_t:
        lever *= tan_heel / tan_t
    return math.copysign(lever, heel_rad)


@compiled
def box_body(volume_m3: float, heel_rad: float, tan_trim: float, length: float,
             breadth: float) -> Tuple[float, float, float, float, float, float, float,
                                      float, float]:
    """
    Solve the exact water body on the flat walled deck (``box_deck``'s method).

    Return (D, H, xi_c, eta_c, zeta_c, wet_fraction, n3, drop_long, drop_tran): D the
    depth in the low forward corner, H = h / n3 the depth the free surface would have
    over the deck centre (negative if the centre is dry), the centroid, the wetted
    fraction of the deck, n3 and the two depth drops across the deck.
    """
    sec_alpha = math.sqrt(1.0 + tan_trim * tan_trim)
    q = math.tan(heel_rad) * sec_alpha  # d(depth)/d(eta)
    n3 = math.cos(heel_rad) / sec_alpha
    drop_long = tan_trim * length
    drop_tran = abs(q) * breadth
    if drop_long <= drop_tran:
        s, t, u_is_long = drop_long, drop_tran, True
    else:
        s, t, u_is_long = drop_tran, drop_long, False
    g = volume_m3 / (length * breadth)  # mean depth over the deck

    if g <= 0.0:
        # Empty: the centroid is the lowest deck point (limit of V -> 0).
        xi_c = 0.5 * length if drop_long > 0.0 else 0.0
        eta_c = math.copysign(0.5 * breadth, q) if q != 0.0 else 0.0
        return (0.0, -0.5 * (s + t), xi_c, eta_c, 0.0, 0.0, n3, drop_long, drop_tran)

    # m0 = g; mu, mv: first moments of the depth in u and v; mz: integral of depth^2 / 2.
    if t <= 0.0:
        depth = g
        m0 = g
        mu = mv = 0.5 * g
        mz = 0.5 * g * g
        wet = 1.0
    elif g <= s * s / (6.0 * t):
        # Regime 1: tetrahedron in the low corner (only possible for s > 0).
        depth = (6.0 * s * t * g) ** (1.0 / 3.0)
        m0 = depth * depth * depth / (6.0 * s * t)
        mu = m0 * depth / (4.0 * s)
        mv = m0 * depth / (4.0 * t)
        mz = m0 * depth * 0.25
        wet = depth * depth / (2.0 * s * t)
    elif g <= (t * t - t * s + s * s / 3.0) / (2.0 * t):
        # Regime 2: spans the gentle (u) direction, against the steep (v = 0) wall only.
        depth = 0.5 * s + math.sqrt(max(2.0 * t * g - s * s / 12.0, 0.0))
        depth = min(max(depth, s), t)
        d2 = depth * depth
        m0 = (d2 - depth * s + s * s / 3.0) / (2.0 * t)
        mu = (0.5 * d2 - 2.0 * depth * s / 3.0 + 0.25 * s * s) / (2.0 * t)
        cube = d2 * depth - 1.5 * d2 * s + depth * s * s - 0.25 * s * s * s
        mv = cube / (6.0 * t * t)
        mz = cube / (6.0 * t)
        wet = (depth - 0.5 * s) / t
    elif s > 0.0 and g < 0.5 * (s + t):
        # Regime 3: all wet except a tetrahedron of depth deficit e in the high corner.
        # Solve e^3 / (6 s t) - e + k = 0 on [0, s]; convex, slope in [-1, -1/2].
        k = 0.5 * (s + t) - g
        st6 = 6.0 * s * t
        e = k
        for _ in range(BOX_NEWTON_MAX_ITER):
            f = e * e * e / st6 - e + k
            step = f / (1.0 - 3.0 * e * e / st6)
            e += step
            if step <= 1e-15 * s:
                break
        e = min(max(e, 0.0), s)
        depth = s + t - e
        dry = e * e * e / st6
        mean = depth - 0.5 * (s + t)
        m0 = mean + dry
        mu = 0.5 * depth - s / 3.0 - 0.25 * t + dry * (1.0 - e / (4.0 * s))
        mv = 0.5 * depth - 0.25 * s - t / 3.0 + dry * (1.0 - e / (4.0 * t))
        mz = 0.5 * (mean * mean + (s * s + t * t) / 12.0) - dry * e * 0.25
        wet = 1.0 - e * e / (2.0 * s * t)
    else:
        # Regime 4: the whole deck is wet.
        depth = g + 0.5 * (s + t)
        m0 = g
        mu = 0.5 * depth - s / 3.0 - 0.25 * t
        mv = 0.5 * depth - 0.25 * s - t / 3.0
        mz = 0.5 * (g * g + (s * s + t * t) / 12.0)
        wet = 1.0

    if u_is_long:
        frac_aft, frac_side = mu / m0, mv / m0
    else:
        frac_aft, frac_side = mv / m0, mu / m0
    xi_c = length * (0.5 - frac_aft) if drop_long > 0.0 else 0.0
    eta_c = math.copysign(breadth * (0.5 - frac_side), q) if q != 0.0 else 0.0
    zeta_c = mz / m0
    return (depth, depth - 0.5 * (s + t), xi_c, eta_c, zeta_c, wet, n3, drop_long, drop_tran)


@compiled
def box_lever(volume_m3: float, heel_rad: float, tan_trim: float, length: float,
              breadth: float, g_g_m: float, trim_in_rotation: bool) -> float:
    """
    Return the box water's heeling lever (m), the convention of eq. (16).

    eta_c cos(phi) + (zeta_c - G_g) sin(phi); with ``trim_in_rotation`` zeta_c is its
    height zeta_c cos(alpha) - xi_c sin(alpha) in the trimmed, unheeled frame.
    """
    if volume_m3 == 0.0 or heel_rad == 0.0:
        return 0.0
    _, _, xi_c, eta_c, zeta_c, _, _, _, _ = box_body(volume_m3, heel_rad, tan_trim, length,
                                                     breadth)
    if trim_in_rotation:
        sec_alpha = math.sqrt(1.0 + tan_trim * tan_trim)
        zeta_c = (zeta_c - xi_c * tan_trim) / sec_alpha
    return eta_c * math.cos(heel_rad) + (zeta_c - g_g_m) * math.sin(heel_rad)


@optioned
def water_lever(water_kg: float, heel_rad: float, p: Array, tan_trim: float) -> float:
    """Return the heeling lever (m) of the water on G deck: eq. (16), (15) or the box."""
    volume = water_kg / p[P_WATER_DENSITY]
    if WATER_FORMULA == WATER_BOX:
        if volume <= 0.0:
            return 0.0
        heel = max(-MAX_WATER_HEEL_RAD, min(MAX_WATER_HEEL_RAD, heel_rad))
        return box_lever(volume, heel, tan_trim, p[P_DECK_LENGTH], p[P_BREADTH],
                         p[P_G_G], False)
    return wedge_lever(volume, heel_rad, p[P_BREADTH], p[P_BREADTH_CUBED], tan_trim,
                       p[P_G_G], WATER_FORMULA, COSPHI_IN_KW)


@optioned
def water_moment(water_kg: float, heel_rad: float, p: Array, tan_trim: float) -> float:
    """Return K_w (N m, positive heels to starboard) = m_w g lever at trim tan(alpha)."""
    return float(water_kg * p[P_GRAVITY] * water_lever(water_kg, heel_rad, p, tan_trim))


@compiled
def bow_squat(speed_m_s: float, p: Array) -> float:
    """
    Return the squat of the bow (m, down) at a speed through the water (ICORELS).

    S_b = 2.4 (nabla / L^2) F_nh^2 / sqrt(1 - F_nh^2), F_nh = V / sqrt(g h), h the
    water depth (0: deep water, no squat); F_nh held at MAX_DEPTH_FROUDE.  Hua §4(5):
    the squat increases the trim by the bow, and so the ingress; §4(8): it moves the
    centre of the lateral added mass forward.
    """
    depth = p[P_WATER_DEPTH]
    if depth <= 0.0:
        return 0.0
    froude = min(speed_m_s / math.sqrt(p[P_GRAVITY] * depth), MAX_DEPTH_FROUDE)
    f2 = froude * froude
    length = p[P_LENGTH]
    return float(ICORELS_BOW_SQUAT * p[P_DISPLACEMENT_VOLUME] / (length * length) * f2
                 / math.sqrt(1.0 - f2))


@compiled
def squat_ingress_rate(ingress_kg_s: float, squat_m: float, p: Array) -> float:
    """
    Return the ingress rate with the bow opening's sill lowered by the bow squat.

    The run's rate q is read as the flow over the sill of the bow opening, a weir
    q = c H^(3/2) (c = rho C_d (2/3) b sqrt(2 g), b its width): its head H0 = (q/c)^(2/3)
    becomes H0 + S_b.  Hua §3: water entered "when the bow wave height exceeded the actual
    free board"; §4(5): the squat's trim "will result in a higher ingress rate".
    """
    if ingress_kg_s <= 0.0:
        return ingress_kg_s
    weir = p[P_OPENING_WEIR]
    head = (ingress_kg_s / weir) ** (2.0 / 3.0) + squat_m
    return float(weir * head ** 1.5)


@compiled
def squat_trim_m(squat_m: float, p: Array) -> float:
    """Return the trim by the head the squat adds (m): twice its share of the bow squat."""
    return float(2.0 * p[P_SQUAT_TRIM_SHARE] * squat_m)


@compiled
def squat_x_a_shift_m(trim_m: float, p: Array) -> float:
    """
    Return how far forward a trim by the head moves the centre of the lateral added mass.

    Strip theory with the sectional sway added mass proportional to the local draught
    squared (slender body, a flat plate of depth T(x): pi rho T^2 / 2 per unit length),
    T(x) = d + trim x / L along a prismatic hull: x_a shifts by
    int x T^2 / int T^2 = trim L / (6 (d + trim^2 / (12 d))).  Hua §4(8).
    """
    d = p[P_DRAUGHT]
    return float(trim_m * p[P_LENGTH] / (6.0 * (d + trim_m * trim_m / (12.0 * d))))


# ------------------------------------------------------- right-hand side (§2, §3)

@optioned
def rhs(y: Array, rudder_cmd_rad: float, throttle: float, ingress_kg_s: float, p: Array,
        out: Array, loads: Array) -> None:
    """
    Write dy/dt into ``out`` and the ``Loads`` values into ``loads``.

    Inputs: the commanded rudder angle (saturated, then followed by the rate-limited
    servo), the throttle (fraction of the thrust at the service speed) and the ingress
    rate.  Eqs. (6)-(14), (16); the module docstring of ``dynamics`` has the system.
    """
    u, v, r, phi, p_roll, psi = y[U], y[V], y[R], y[PHI], y[P], y[PSI]
    m_w, delta = y[MW], y[DELTA]
    speed = math.sqrt(u * u + v * v)
    speed_nd = max(speed, MIN_SPEED_M_S)
    beta = max(-MAX_DRIFT_RAD, min(MAX_DRIFT_RAD, math.atan2(-v, u)))
    r_nd = r * p[P_LENGTH] / speed_nd
    q_force = p[P_Q_FORCE] * speed_nd * speed_nd
    q_moment = p[P_Q_MOMENT] * speed_nd * speed_nd
    abs_beta, abs_r = abs(beta), abs(r_nd)
    # Eq. (9): hull lifting force.
    y_h0 = q_force * (p[P_Y_BETA] * beta + p[P_Y_R] * r_nd + p[P_Y_BB] * beta * abs_beta
                      + p[P_Y_BR] * beta * abs_r + p[P_Y_RR] * r_nd * abs_r)
    # Eq. (10): upright yaw moment; eq. (11): heel coupling (Hirano eq. 9).
    nb, nr = p[P_N_BETA], p[P_N_R]
    n_h0 = q_moment * (nb * beta + nr * r_nd + p[P_N_RR] * r_nd * abs_r
                       + p[P_N_BBR] * beta * beta * r_nd + p[P_N_BRR] * beta * r_nd * r_nd)
    heel_deg = math.degrees(abs(phi))
    if HEEL_COUPLING == COUPLING_CAP:
        heel_deg = min(heel_deg, p[P_HEEL_CAP_DEG])
    ratio_b = p[P_KAPPA_BETA] * heel_deg
    ratio_r = p[P_KAPPA_R] * heel_deg
    if HEEL_COUPLING != COUPLING_LINEAR:
        ratio_r = max(ratio_r, -1.0)
    n_h1 = q_moment * (ratio_b * nb * beta + ratio_r * nr * r_nd + p[P_N_PHI] * phi)
    # Eq. (6): propulsion minus resistance.
    if RESISTANCE_SPEED == SPEED_U:
        resistance = p[P_RESISTANCE] * u * abs(u)
    else:
        resistance = p[P_RESISTANCE] * speed * speed * (u / max(abs(u), MIN_SPEED_M_S))
    x_prop = throttle * p[P_FULL_THRUST] - resistance
    # Shallow water, Hua §4(5) and §4(8): the squat at the speed through the water.
    squat = bow_squat(speed, p) if SQUAT_INGRESS or SQUAT_TRIM or SQUAT_X_A else 0.0
    inflow = squat_ingress_rate(ingress_kg_s, squat, p) if SQUAT_INGRESS else ingress_kg_s
    if p[P_INGRESS_DRAG] != 0.0:
        # Momentum of the inflow: water entering at rest is accelerated to u [C].
        x_prop -= p[P_INGRESS_DRAG] * inflow * u
    # Hirano §2.5: MMG rudder normal force.
    if delta == 0.0:  # midships (every paper run): sin and cos of +-0 are exact
        sin_d, cos_d = delta, 1.0
    else:
        sin_d, cos_d = math.sin(delta), math.cos(delta)
    u_r = max(u, MIN_RUDDER_INFLOW_M_S)
    if RUDDER_INFLOW:
        v_r = p[P_GAMMA_R] * (v + p[P_RUDDER_L] * r)
        sin_alpha = math.sin(delta + math.atan(v_r / u_r))
        inflow2 = u_r * u_r + v_r * v_r
    else:
        sin_alpha = sin_d  # alpha_R = delta
        inflow2 = u_r * u_r
    f_n = p[P_RUDDER_Q] * inflow2 * sin_alpha
    x_r = -p[P_RUDDER_X] * f_n * sin_d
    y_r = -p[P_RUDDER_Y] * f_n * cos_d
    n_r = -p[P_RUDDER_N] * f_n * cos_d
    k_r = p[P_RUDDER_K] * f_n * cos_d
    m, m_x, m_y, x_a = p[P_MASS], p[P_MASS_X], p[P_MASS_Y], p[P_X_A]
    inv_11, inv_12, inv_22 = p[P_INV_11], p[P_INV_12], p[P_INV_22]
    tan_trim = p[P_TAN_TRIM]
    if SQUAT_TRIM:
        tan_trim += squat_trim_m(squat, p) / p[P_LENGTH]
    if SQUAT_X_A:
        x_a += squat_x_a_shift_m(squat_trim_m(squat, p), p)
        a11, a12, a22 = m + m_y, m_y * x_a, p[P_YAW_INERTIA]
        det = a11 * a22 - a12 * a12
        inv_11, inv_12, inv_22 = a22 / det, -a12 / det, a11 / det
    if FREEZE_TURNING:
        du = dv = dr = 0.0
    else:
        x_sum = (m + m_y) * v * r + x_prop + x_r
        n_sum = n_h0 + n_h1 + n_r
        if XA_CENTRIPETAL_TERMS:
            x_sum += m_y * x_a * r * r
            n_sum -= m_y * x_a * u * r
        du = x_sum / (m + m_x)
        y_sum = -(m + m_x) * u * r + y_h0 + y_r
        dv = inv_11 * y_sum + inv_12 * n_sum
        dr = inv_12 * y_sum + inv_22 * n_sum
    # Eqs. (12), (14): heeling moment of turning, K_turn = -Z_h Y_h.
    z_h = force_depth(phi, p[P_OG], p[P_DRAUGHT], p[P_BREADTH], p[P_HH_OVER_DE])
    y_turn = y_h0
    if TURNING_FORCE == TURNING_STEADY:
        y_turn -= m_x * u * r
    elif TURNING_FORCE == TURNING_FULL:
        y_turn += -m_y * dv - m_x * u * r - m_y * x_a * dr
    k_turn = -z_h * y_turn
    k_water = water_moment(m_w, phi, p, tan_trim)
    k_restoring = -p[P_WEIGHT] * gz_arm(phi, p[P_GM], GZ_CURVE)
    k_damping = -p[P_ROLL_DAMPING] * p_roll
    roll_inertia = p[P_ROLL_INERTIA]
    if WATER_ROLL_INERTIA:
        # The deck water moving with the ship (Hua's quasi-static water) has its own
        # moment of inertia about the roll axis: m_w r_w^2, r_w at its outermost.
        roll_inertia += m_w * p[P_WATER_GYRATION_SQ]
    dp = (k_turn + k_r + k_water + k_restoring + k_damping) / roll_inertia
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    rudder_max, rate = p[P_RUDDER_MAX], p[P_RUDDER_RATE]
    rudder_target = max(-rudder_max, min(rudder_max, rudder_cmd_rad))
    d_delta = max(-rate, min(rate, (rudder_target - delta) / p[P_RUDDER_TAU]))
    out[U] = du
    out[V] = dv
    out[R] = dr
    out[PHI] = p_roll
    out[P] = dp
    out[PSI] = r
    out[X0] = u * cos_psi - v * sin_psi + p[P_CURRENT_NORTH]
    out[Y0] = u * sin_psi + v * cos_psi + p[P_CURRENT_EAST]
    out[MW] = inflow
    out[DELTA] = d_delta
    loads[0] = k_water
    loads[1] = k_turn
    loads[2] = k_restoring
    loads[3] = k_r
    loads[4] = k_damping
    loads[5] = y_h0
    loads[6] = n_h0 + n_h1
    loads[7] = x_prop


# ------------------------------------------------------------ integrators (§7)

@optioned
def rk4_step(y: Array, rudder_cmd_rad: float, throttle: float, ingress_kg_s: float,
             h: float, p: Array, work: Array, out: Array) -> None:
    """
    Write into ``out`` one classical fourth-order Runge-Kutta step of ``h`` from y.

    The stages k1..k4 go to the rows ``W_K1``.. of ``work``, each from one call of the
    right-hand side in a loop (one inlined copy of it, not four).
    """
    tmp, loads = work[W_TMP], work[W_LOADS]
    for stage in range(4):
        if stage == 0:
            for i in range(N_STATE):
                tmp[i] = y[i]
        else:
            c = h if stage == 3 else 0.5 * h
            for i in range(N_STATE):
                tmp[i] = y[i] + c * work[W_K1 + stage - 1, i]
        rhs(tmp, rudder_cmd_rad, throttle, ingress_kg_s, p, work[W_K1 + stage], loads)
    sixth = h / 6.0
    for i in range(N_STATE):
        out[i] = y[i] + sixth * (work[W_K1, i] + 2.0 * (work[W_K2, i] + work[W_K3, i])
                                 + work[W_K4, i])


@compiled
def solve_in_place(matrix: Array, vector: Array) -> None:
    """
    Overwrite ``vector`` with the solution x of ``matrix`` x = vector (``matrix`` is spent).

    Gaussian elimination with partial pivoting (the first largest |pivot| of a column),
    multipliers by division, then back substitution, each sum in index order: IEEE
    operations in a fixed order, so the bits do not depend on the CPU, as LAPACK's
    blocked, vectorised kernels' do.  A singular matrix (a zero pivot) gives x = NaN.
    """
    n = vector.shape[0]
    for k in range(n):
        pivot = k
        largest = abs(matrix[k, k])
        for i in range(k + 1, n):
            if abs(matrix[i, k]) > largest:
                pivot, largest = i, abs(matrix[i, k])
        if largest == 0.0:
            vector[:] = math.nan
            return
        if pivot != k:
            for j in range(k, n):
                matrix[k, j], matrix[pivot, j] = matrix[pivot, j], matrix[k, j]
            vector[k], vector[pivot] = vector[pivot], vector[k]
        for i in range(k + 1, n):
            factor = matrix[i, k] / matrix[k, k]
            for j in range(k + 1, n):
                matrix[i, j] -= factor * matrix[k, j]
            vector[i] -= factor * vector[k]
    for i in range(n - 1, -1, -1):
        total = vector[i]
        for j in range(i + 1, n):
            total -= matrix[i, j] * vector[j]
        vector[i] = total / matrix[i, i]


@optioned
def pade_step(y: Array, rudder_cmd_rad: float, throttle: float, ingress_kg_s: float,
              h: float, p: Array, work: Array, out: Array) -> None:
    """
    Write into ``out`` one linearly implicit (1,1) Pade step of ``h`` from y.

    y_{n+1} = y_n + h (I - (h/2) J_n)^-1 f(y_n), J_n by central differences with the
    steps 1e-6 max(|y_j|, JACOBIAN_SCALE[j]) (Price, Twizell & Wang 1987).  The linear
    system is solved by ``solve_in_place``: the same operations in the same order on
    every CPU (LAPACK's result depended on the BLAS kernel the CPU selects).
    """
    f0, plus, minus, f_plus, f_minus, increment, loads = (
        work[W_K1], work[W_K2], work[W_K3], work[W_K4], work[W_TMP], work[W_INCREMENT],
        work[W_LOADS])
    jacobian = work[W_JACOBIAN:W_JACOBIAN + N_STATE]
    matrix = work[W_MATRIX:W_MATRIX + N_STATE]
    rhs(y, rudder_cmd_rad, throttle, ingress_kg_s, p, f0, loads)
    for j in range(N_STATE):
        eps = 1e-6 * max(abs(y[j]), JACOBIAN_SCALE[j])
        for i in range(N_STATE):
            plus[i] = y[i]
            minus[i] = y[i]
        plus[j] += eps
        minus[j] -= eps
        rhs(plus, rudder_cmd_rad, throttle, ingress_kg_s, p, f_plus, loads)
        rhs(minus, rudder_cmd_rad, throttle, ingress_kg_s, p, f_minus, loads)
        for i in range(N_STATE):
            jacobian[i, j] = (f_plus[i] - f_minus[i]) / (2.0 * eps)
    for i in range(N_STATE):
        for j in range(N_STATE):
            matrix[i, j] = (1.0 if i == j else 0.0) - 0.5 * h * jacobian[i, j]
        increment[i] = h * f0[i]
    solve_in_place(matrix, increment)
    for i in range(N_STATE):
        out[i] = y[i] + increment[i]
    # The rudder stops at its stop: the step's servo factor (1 - h/2tau)/(1 + h/2tau) is
    # negative for h > 2 tau, so a long step would otherwise swing it past the stop.
    rudder_max = p[P_RUDDER_MAX]
    out[DELTA] = max(-rudder_max, min(rudder_max, out[DELTA]))


# ------------------------------------------------------------------ a run (§4, §7)

@optioned
def latch_speed(run: Array) -> float:
    """Return the speed the ingress latch compares: V = hypot(u, v), or u."""
    if INGRESS_LATCH_SPEED == SPEED_U:
        return float(run[U])
    return math.hypot(run[U], run[V])


@optioned
def update_ingress(run: Array, phases: Array, n_phases: int) -> None:
    """
    Start the phases that are due and latch the running one off (once per step).

    A phase starts at its start time (within TIME_TOLERANCE_S); the speed then is its
    reference.  It stops for good once its duration has elapsed or the latch speed is
    below its stop fraction of the reference; the ingress rate in force follows.
    """
    t = run[R_TIME] + TIME_TOLERANCE_S
    index = int(run[R_PHASE])
    while index + 1 < n_phases and phases[index + 1, PH_START] <= t:
        index += 1
        run[R_INGRESS_ON] = 1.0 if phases[index, PH_RATE] > 0.0 else 0.0
        run[R_REFERENCE_SPEED] = latch_speed(run)
    run[R_PHASE] = index
    if run[R_INGRESS_ON] != 0.0:
        duration = phases[index, PH_DURATION]
        fraction = phases[index, PH_STOP_FRACTION]
        expired = not math.isnan(duration) and t >= phases[index, PH_START] + duration
        slowed = (not math.isnan(fraction)
                  and latch_speed(run) < fraction * run[R_REFERENCE_SPEED])
        if expired or slowed:
            run[R_INGRESS_ON] = 0.0
            run[R_INGRESS_STOP] = run[R_TIME]
    run[R_INGRESS] = phases[index, PH_RATE] if run[R_INGRESS_ON] != 0.0 else 0.0


@optioned
def start_run(run: Array, initial: Array, rudder_cmd_rad: float, throttle: float,
              phases: Array, n_phases: int) -> None:
    """Set the run record to t = 0: the initial state and inputs, phases due at 0."""
    for i in range(N_STATE):
        run[i] = initial[i]
    run[R_TIME] = 0.0
    run[R_STEPS] = 0.0
    run[R_CAPSIZED] = 0.0
    run[R_CAPSIZE_TIME] = math.nan
    run[R_INGRESS_STOP] = math.nan
    run[R_RUDDER_CMD] = rudder_cmd_rad
    run[R_THROTTLE] = throttle
    run[R_INGRESS] = 0.0
    run[R_PHASE] = -1.0
    run[R_REFERENCE_SPEED] = 0.0
    run[R_INGRESS_ON] = 0.0
    update_ingress(run, phases, n_phases)


@compiled
def apply_command(run: Array, rudder_cmd_rad: float, throttle: float) -> None:
    """Command the rudder and the throttle (clamped to [-1, 1]); NaN leaves one as it is."""
    if not math.isnan(rudder_cmd_rad):
        run[R_RUDDER_CMD] = rudder_cmd_rad
    if not math.isnan(throttle):
        run[R_THROTTLE] = max(-1.0, min(1.0, throttle))


@compiled
def finished(run: Array, case: Array) -> bool:
    """Whether the run is over: capsized, or at its end time."""
    return bool(run[R_CAPSIZED] != 0.0 or run[R_TIME] >= case[K_T_END] - TIME_TOLERANCE_S)


@optioned
def advance(run: Array, case: Array, p: Array, phases: Array, n_phases: int,
            work: Array) -> bool:
    """
    Advance the run one step; return False once capsized (nothing done).

    Update the ingress latch, integrate with the inputs in force, and stop when |phi|
    reaches the stop angle, with the state and time interpolated to the crossing.
    """
    if run[R_CAPSIZED] != 0.0:
        return False
    update_ingress(run, phases, n_phases)
    old = run[:N_STATE]
    new = work[W_NEW]
    dt = case[K_DT]
    if case[K_INTEGRATOR] == RK4:
        rk4_step(old, run[R_RUDDER_CMD], run[R_THROTTLE], run[R_INGRESS], dt, p, work, new)
    else:
        pade_step(old, run[R_RUDDER_CMD], run[R_THROTTLE], run[R_INGRESS], dt, p, work, new)
    run[R_STEPS] += 1.0
    new_time = run[R_STEPS] * dt
    stop = case[K_STOP_HEEL]
    if abs(new[PHI]) >= stop:
        fraction = (stop - abs(old[PHI])) / (abs(new[PHI]) - abs(old[PHI]))
        for i in range(N_STATE):
            new[i] = old[i] + fraction * (new[i] - old[i])
        new_time = run[R_TIME] + fraction * dt
        run[R_CAPSIZED] = 1.0
        run[R_CAPSIZE_TIME] = new_time
    for i in range(N_STATE):
        run[i] = new[i]
    run[R_TIME] = new_time
    return True


@optioned
def evaluate(run: Array, p: Array, out: Array, loads: Array) -> None:
    """Write the derivatives and loads at the run's state with its inputs in force."""
    rhs(run[:N_STATE], run[R_RUDDER_CMD], run[R_THROTTLE], run[R_INGRESS], p, out, loads)


# ---------------------------------------------------------- whole runs (batches)

@optioned
def run_case(case: Array, p: Array, phases: Array, n_phases: int,
             initial: Array, rudder_cmd_rad: float, throttle: float, commands: Array,
             n_commands: int, every: int, time_out: Array, heel_out: Array,
             history: Array, outcome: Array) -> int:
    """
    Run one case to its end as the offline runner does; return the rows of ``history``.

    Commands act at their tick (after that many steps, before the next); every sample
    (t = 0, each step) is recorded into ``time_out`` and ``heel_out``, and every
    ``every``-th sample and the last into ``history`` (time, then the state) if
    ``every`` > 0.  The run stops early, with status NON_FINITE, at the first sample
    with a non-finite state (that sample is not recorded).
    """
    run = np.empty(N_RUN)
    work = np.empty((WORK_ROWS, N_STATE))
    start_run(run, initial, rudder_cmd_rad, throttle, phases, n_phases)
    outcome[O_STATUS] = OK
    outcome[O_PSI0] = run[PSI]
    next_command = 0
    rows = 0
    tick = 0
    while True:
        while next_command < n_commands and commands[next_command, CM_TICK] == tick:
            apply_command(run, commands[next_command, CM_RUDDER],
                          commands[next_command, CM_THROTTLE])
            next_command += 1
        finite = True
        for i in range(N_STATE):
            if not math.isfinite(run[i]):
                finite = False
        if not finite:
            outcome[O_STATUS] = NON_FINITE
            break
        if tick >= time_out.shape[0]:
            outcome[O_STATUS] = OVERFLOW
            break
        time_out[tick] = run[R_TIME]
        heel_out[tick] = run[PHI]
        for i in range(N_STATE):
            outcome[O_STATE + i] = run[i]
        done = finished(run, case)
        if every > 0 and (tick % every == 0 or done):
            history[rows, 0] = run[R_TIME]
            for i in range(N_STATE):
                history[rows, 1 + i] = run[i]
            rows += 1
        tick += 1
        if done:
            break
        advance(run, case, p, phases, n_phases, work)
    outcome[O_SAMPLES] = tick
    outcome[O_CAPSIZED] = run[R_CAPSIZED]
    outcome[O_CAPSIZE_TIME] = run[R_CAPSIZE_TIME]
    outcome[O_INGRESS_STOP] = run[R_INGRESS_STOP]
    return rows


@optioned
def run_cases(indices: Codes, cases: Array, params: Array, phases: Array, n_phases: Codes,
              initial_states: Array, initial_inputs: Array, commands: Array,
              n_commands: Codes, every: int, times: Array, heels: Array, histories: Array,
              rows: Codes, outcomes: Array) -> None:
    """
    Run the cases ``indices``: ``run_case`` on row i of every array for each i.

    ``initial_inputs`` holds the initial rudder command and throttle of each case.
    ``run_cases`` runs them one after the other, ``run_cases_parallel`` (the same
    function compiled with ``parallel``) on all of numba's threads.
    """
    for n in prange(indices.shape[0]):
        i = indices[n]
        rows[i] = run_case(cases[i], params[i], phases[i], n_phases[i], initial_states[i],
                           initial_inputs[i, 0], initial_inputs[i, 1], commands[i],
                           n_commands[i], every, times[i], heels[i], histories[i],
                           outcomes[i])


# ------------------------------------------------------------ option sets

class Kernel(NamedTuple):
    """The functions that read the option set, compiled for one (``specialised``)."""

    water_lever: Callable[..., float]
    water_moment: Callable[..., float]
    rhs: Callable[..., None]
    rk4_step: Callable[..., None]
    pade_step: Callable[..., None]
    latch_speed: Callable[..., float]
    update_ingress: Callable[..., None]
    start_run: Callable[..., None]
    advance: Callable[..., bool]
    evaluate: Callable[..., None]
    run_case: Callable[..., int]
    run_cases: Callable[..., None]
    run_cases_parallel: Callable[..., None]


SPECIALISATIONS: Dict[Tuple[int, ...], Kernel] = {}
"""The option sets specialised so far, by their codes."""
_SPECIALISING = threading.Lock()


def specialised(codes: Union[Sequence[int], Codes]) -> Kernel:
    """
    Return the kernel for an option set (``OPTION_CODES``, as ``c`` of ``model_parameters``).

    Each option set gets its own copies of the ``optioned`` functions, in which the
    options are constants (``WATER_FORMULA``, ... bound to the codes), so that numba
    compiles one right-hand side per option set with no option branch left in it.  The
    copies run the functions' one source; they are compiled at their first call (or
    loaded from numba's cache, named by the codes), so only what is used is compiled.
    """
    key = tuple(int(code) for code in codes)
    found = SPECIALISATIONS.get(key)
    if found is not None:
        return found
    if len(key) != N_CODES:
        raise ValueError(f'option codes {key}: expected {N_CODES} of them')
    with _SPECIALISING:
        if key not in SPECIALISATIONS:
            namespace = dict(globals())
            namespace.update(zip(OPTION_CONSTANTS, key))
            tag = '_'.join(str(code) for code in key)
            for name, template in _TEMPLATES.items():
                namespace[name] = compiled(_bound(template, name, namespace, tag),
                                           inline=name in INLINED)
            namespace['run_cases_parallel'] = compiled_parallel(
                _bound(_TEMPLATES['run_cases'], 'run_cases_parallel', namespace, tag))
            SPECIALISATIONS[key] = Kernel(**{name: namespace[name] for name in Kernel._fields})
        return SPECIALISATIONS[key]


def _bound(template: Callable[..., Any], name: str, namespace: Dict[str, Any],
           tag: str) -> Callable[..., Any]:
    """Return a copy of ``template`` whose globals are ``namespace``, named for the tag."""
    func = types.FunctionType(template.__code__, namespace, name, template.__defaults__,
                              template.__closure__)
    func.__qualname__ = f'{name}__options_{tag}'  # numba's cache file is named by it
    func.__doc__ = template.__doc__
    func.__annotations__ = template.__annotations__
    return func
