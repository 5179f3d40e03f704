"""
Right-hand side of the 4-DOF equations of motion, Hua eqs. (1)-(14) and (16).

State vector (model frame of MODEL.md §1.1: x forward, y starboard, z down, axes
horizontal and yawing with the ship; heel about the horizontal x axis):

    [u, v, r, phi, p, psi, x0, y0, m_w, delta]

u, v (m/s) velocities through the water, r (rad/s) yaw rate (bow to starboard > 0),
phi (rad) heel (starboard down > 0), p = dphi/dt (rad/s), psi (rad) heading clockwise
from north, x0 north and y0 east (m), m_w (kg) water on G deck, delta (rad) actual
rudder angle (starboard helm > 0).  Inputs: the commanded rudder angle (rad, same
sign), the throttle (fraction of the thrust that holds the 22 kn service speed) and
the ingress rate (kg/s).

Assembled system (MODEL.md §2):

    (m + m_x) du/dt                   = (m + m_y) v r + X(u) + X_r
    (m + m_y) dv/dt + m_y x_a dr/dt   = -(m + m_x) u r + Y_h0 + Y_r
    m_y x_a dv/dt + (I_zz + J_zz) dr/dt = N_h0 + N_h1 + N_r
    (I_xx + J_xx) d2phi/dt2           = -B44 p - W GZ(phi) + K_turn + K_r + K_w

With K_turn = -Z_h Y_h (option 'full') the roll row gains the sway and yaw
accelerations; the system stays block-triangular, so the 2x2 sway-yaw solve is
followed by the roll row (the 4x4 solve written out).  Option 'steady' uses the
force of Hirano's steady-turn identification of Z_h, Y_h0 - m_x u r (eq. 7 without
the acceleration terms).
"""

from dataclasses import dataclass
import math
from typing import List, NamedTuple, Sequence, Tuple

from herald_sim.model.deck_water import DeckWater
from herald_sim.model.hydrostatics import gz_m, lateral_force_depth_m
from herald_sim.model.particulars import known, ModelConfig, resolve_derived

STATE_NAMES = ('u', 'v', 'r', 'phi', 'p', 'psi', 'x0', 'y0', 'm_w', 'delta')
STATE_UNITS = ('m/s', 'm/s', 'rad/s', 'rad', 'rad/s', 'rad', 'm', 'm', 'kg', 'rad')
U, V, R, PHI, P, PSI, X0, Y0, MW, DELTA = range(len(STATE_NAMES))

MIN_SPEED_M_S = 0.5
"""Speed floor of the nondimensionalisation (MODEL.md §7 guards)."""
MAX_DRIFT_RAD = 0.5 * math.pi
MIN_RUDDER_INFLOW_M_S = 0.1


class Inputs(NamedTuple):
    """Control inputs held over a step."""

    rudder_cmd_rad: float = 0.0
    """Commanded rudder angle, starboard helm > 0 (saturated and rate-limited)."""
    throttle: float = 0.0
    """Thrust as a fraction of the resistance at the 22 kn service speed, in [-1, 1]."""
    ingress_kg_s: float = 0.0
    """Rate of water flowing onto G deck."""


class Loads(NamedTuple):
    """Forces (N) and roll moments (N m, positive heels to starboard) at one state."""

    roll_water: float
    roll_turning: float
    roll_restoring: float
    roll_rudder: float
    roll_damping: float
    sway_hull_lift: float
    yaw_hull: float
    surge_propulsion: float


@dataclass(frozen=True)
class Current:
    """Earth-fixed current for the ground track only (MODEL.md §4.3); no dynamic effect."""

    north_m_s: float = 0.0
    east_m_s: float = 0.0


class ShipDynamics:
    """
    Evaluate the equations of motion for one configuration.

    Constants are computed once here; ``evaluate`` is the hot path, written in
    scalar ``math`` for speed.  ``freeze_turning`` holds u, v, r (Run 1: roll only).
    """

    def __init__(self, config: ModelConfig, freeze_turning: bool = False,
                 current: Current = Current()) -> None:
        config = resolve_derived(config)
        self.config = config
        self.freeze_turning = freeze_turning
        self.current = current
        ship, hull, rudder, opt = config.ship, config.hull, config.rudder, config.options
        m = ship.mass_kg
        rho = ship.water_density_kg_m3
        length, draught = ship.length_m, ship.draught_m
        self._length = length
        self._q_force = 0.5 * rho * length * draught
        self._q_moment = self._q_force * length
        self._m = m
        self._m_x = ship.mx_over_m * m
        self._m_y = ship.my_over_m * m
        i_zz = m * (ship.kzz_over_length * length) ** 2
        kzz_added = (ship.kzz_over_length if opt.jzz_scales_with_izz
                     else ship.added_inertia_kzz_over_length)
        j_zz = ship.jzz_over_izz * m * (kzz_added * length) ** 2
        self.roll_inertia_kg_m2 = m * (ship.kxx_over_breadth * ship.breadth_m) ** 2
        self.weight_n = ship.weight_n
        self.roll_damping_n_m_s = 2.0 * ship.roll_damping_ratio * math.sqrt(
            self.weight_n * ship.gm_m * self.roll_inertia_kg_m2)
        # 2x2 sway-yaw mass matrix (eqs. 2, 3, 7, 8) and its inverse.
        a11, a12, a22 = m + self._m_y, self._m_y * ship.x_a_m, i_zz + j_zz
        det = a11 * a22 - a12 * a12
        self._inv = (a22 / det, -a12 / det, a11 / det)
        self._xa = ship.x_a_m
        self._xa_terms = opt.xa_centripetal_terms
        # Eq. (6): thrust = throttle * R(V_service); resistance 1/2 rho L d X'_h0 V^2.
        self._resistance_coeff = self._q_force * hull.resistance_x_h0
        self.full_thrust_n = self._resistance_coeff * ship.service_speed_m_s ** 2
        self._resistance_on_u = opt.resistance_speed == 'u'
        shallow = hull.shallow_water_factor if opt.shallow_water else 1.0
        self._y = (hull.y_beta * shallow, hull.y_r, hull.y_beta_beta, hull.y_beta_r, hull.y_r_r)
        self._n = (hull.n_beta * shallow, hull.n_r, hull.n_r_r, hull.n_beta_beta_r,
                   hull.n_beta_r_r, hull.n_phi)
        self._kappa = (hull.kappa_beta_per_deg, hull.kappa_r_per_deg)
        self._coupling = opt.heel_coupling
        self._heel_cap_deg = math.degrees(opt.heel_cap_rad)
        self._zh = (ship.og_m, draught, ship.breadth_m, ship.hh_over_de)
        self._gm, self._gz_curve = ship.gm_m, opt.gz_curve
        self._turning_force = opt.turning_force
        self._ingress_drag = opt.ingress_momentum_drag
        self.water = DeckWater.from_config(config)
        # MMG rudder (Hirano §2.5).
        self._rudder_q = 0.5 * rho * known(rudder.area_m2) * rudder.lift_slope_f_alpha
        a_h = known(rudder.hull_interaction_a_h)
        self._rudder_x = 1.0 - rudder.thrust_deduction_t_r
        self._rudder_y = 1.0 + a_h
        self._rudder_n = (rudder.x_r_over_length + a_h * rudder.x_h_over_length) * length
        self._rudder_k = (1.0 + a_h) * known(rudder.z_r_m)
        self._rudder_inflow = opt.rudder_inflow
        self._rudder_l = rudder.l_r_over_length * length
        self._gamma_r = known(rudder.flow_straightening_gamma_r)
        self._rudder_max = rudder.max_angle_rad
        self._rudder_rate = rudder.max_rate_rad_s
        self._rudder_tau = rudder.servo_time_constant_s

    def derivatives(self, y: Sequence[float], inputs: Inputs) -> List[float]:
        """Return dy/dt for state ``y`` (see the module docstring)."""
        return self.evaluate(y, inputs)[0]

    def loads(self, y: Sequence[float], inputs: Inputs) -> Loads:
        """Return the force and roll-moment breakdown at state ``y``."""
        return Loads(*self.evaluate(y, inputs)[1])

    def evaluate(self, y: Sequence[float],
                 inputs: Inputs) -> Tuple[List[float], Tuple[float, ...]]:
        """Return (dy/dt as a list, the ``Loads`` values as a tuple) at state ``y``."""
        u, v, r, phi, p, psi, _, _, m_w, delta = y
        speed = math.sqrt(u * u + v * v)
        speed_nd = max(speed, MIN_SPEED_M_S)
        beta = max(-MAX_DRIFT_RAD, min(MAX_DRIFT_RAD, math.atan2(-v, u)))
        r_nd = r * self._length / speed_nd
        q_force = self._q_force * speed_nd * speed_nd
        q_moment = self._q_moment * speed_nd * speed_nd
        abs_beta, abs_r = abs(beta), abs(r_nd)
        # Eq. (9): hull lifting force.
        yb, yr, ybb, ybr, yrr = self._y
        y_h0 = q_force * (yb * beta + yr * r_nd + ybb * beta * abs_beta + ybr * beta * abs_r
                          + yrr * r_nd * abs_r)
        # Eq. (10): upright yaw moment; eq. (11): heel coupling (Hirano eq. 9).
        nb, nr, nrr, nbbr, nbrr, nphi = self._n
        n_h0 = q_moment * (nb * beta + nr * r_nd + nrr * r_nd * abs_r
                           + nbbr * beta * beta * r_nd + nbrr * beta * r_nd * r_nd)
        heel_deg = math.degrees(abs(phi))
        if self._coupling == 'cap':
            heel_deg = min(heel_deg, self._heel_cap_deg)
        ratio_b = self._kappa[0] * heel_deg
        ratio_r = self._kappa[1] * heel_deg
        if self._coupling != 'linear':
            ratio_r = max(ratio_r, -1.0)
        n_h1 = q_moment * (ratio_b * nb * beta + ratio_r * nr * r_nd + nphi * phi)
        # Eq. (6): propulsion minus resistance.
        if self._resistance_on_u:
            resistance = self._resistance_coeff * u * abs(u)
        else:
            resistance = self._resistance_coeff * speed * speed * (u / max(abs(u), MIN_SPEED_M_S))
        x_prop = inputs.throttle * self.full_thrust_n - resistance
        if self._ingress_drag:
            # Momentum of the inflow: water entering at rest is accelerated to u [C].
            x_prop -= self._ingress_drag * inputs.ingress_kg_s * u
        # Hirano §2.5: MMG rudder normal force.
        u_r = max(u, MIN_RUDDER_INFLOW_M_S)
        if self._rudder_inflow:
            v_r = self._gamma_r * (v + self._rudder_l * r)
            alpha_r = delta + math.atan(v_r / u_r)
            inflow2 = u_r * u_r + v_r * v_r
        else:
            alpha_r = delta
            inflow2 = u_r * u_r
        f_n = self._rudder_q * inflow2 * math.sin(alpha_r)
        cos_d = math.cos(delta)
        x_r = -self._rudder_x * f_n * math.sin(delta)
        y_r = -self._rudder_y * f_n * cos_d
        n_r = -self._rudder_n * f_n * cos_d
        k_r = self._rudder_k * f_n * cos_d
        m, m_x, m_y = self._m, self._m_x, self._m_y
        if self.freeze_turning:
            du = dv = dr = 0.0
        else:
            x_sum = (m + m_y) * v * r + x_prop + x_r
            n_sum = n_h0 + n_h1 + n_r
            if self._xa_terms:
                x_sum += m_y * self._xa * r * r
                n_sum -= m_y * self._xa * u * r
            du = x_sum / (m + m_x)
            y_sum = -(m + m_x) * u * r + y_h0 + y_r
            i11, i12, i22 = self._inv
            dv = i11 * y_sum + i12 * n_sum
            dr = i12 * y_sum + i22 * n_sum
        # Eqs. (12), (14): heeling moment of turning, K_turn = -Z_h Y_h.
        z_h = lateral_force_depth_m(phi, *self._zh)
        y_turn = y_h0
        if self._turning_force == 'steady':
            y_turn -= m_x * u * r
        elif self._turning_force == 'full':
            y_turn += -m_y * dv - m_x * u * r - m_y * self._xa * dr
        k_turn = -z_h * y_turn
        k_water = self.water.moment_n_m(m_w, phi)
        k_restoring = -self.weight_n * gz_m(phi, self._gm, self._gz_curve)
        k_damping = -self.roll_damping_n_m_s * p
        dp = (k_turn + k_r + k_water + k_restoring + k_damping) / self.roll_inertia_kg_m2
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        rudder_target = max(-self._rudder_max, min(self._rudder_max, inputs.rudder_cmd_rad))
        d_delta = max(-self._rudder_rate,
                      min(self._rudder_rate, (rudder_target - delta) / self._rudder_tau))
        deriv = [du, dv, dr, p, dp, r,
                 u * cos_psi - v * sin_psi + self.current.north_m_s,
                 u * sin_psi + v * cos_psi + self.current.east_m_s,
                 inputs.ingress_kg_s, d_delta]
        return deriv, (k_water, k_turn, k_restoring, k_r, k_damping, y_h0, n_h0 + n_h1, x_prop)
