"""
Typed ship particulars, hull derivatives, rudder data and model options.

Every field is in SI units with the unit in its name (``_m``, ``_kg``,
``_rad``, ``_m_s`` ...) or is nondimensional as stated.  Defaults are the
reference reading of ``MODEL.md`` (§3, §5, §8) for the Herald of Free
Enterprise (Hua 1996, Tables 1 and 2).
"""

from dataclasses import dataclass, field
import math
from typing import Optional

from herald_sim.model.units import knots_to_m_s

WATER_FORMULAS = ('eq16', 'eq15', 'box')
GZ_CURVES = ('smooth', 'linear')
TURNING_FORCES = ('lift', 'steady', 'full')
HEEL_COUPLINGS = ('clip', 'linear', 'cap')
SPEED_MEASURES = ('V', 'u')


@dataclass(frozen=True)
class ShipParticulars:
    """Main particulars (Hua Table 1) and mass properties (Table 2, MODEL.md §5.1)."""

    length_m: float = 126.1
    breadth_m: float = 22.7
    draught_m: float = 5.7
    block_coefficient: float = 0.525
    gm_m: float = 1.7
    kg_m: float = 9.73
    trim_by_head_m: float = 0.8
    mass_kg: float = 8.6e6
    water_density_kg_m3: float = 1025.0
    gravity_m_s2: float = 9.81
    service_speed_m_s: float = knots_to_m_s(22.0)
    mx_over_m: float = 0.035
    my_over_m: float = 0.73
    kzz_over_length: float = 0.24
    """Yaw radius of gyration of the ship, I_zz = m (kzz L)^2 (Run 7 text)."""
    jzz_over_izz: float = 0.77
    added_inertia_kzz_over_length: float = 0.24
    """J_zz = jzz_over_izz * m (this * L)^2: kept fixed when Run 7 changes I_zz."""
    kxx_over_breadth: float = 0.4
    """Virtual roll radius of gyration, I_xx + J_xx = m (kxx B)^2 (Table 2 'Rr 0.4B')."""
    roll_damping_ratio: float = 0.15
    """B44 as a fraction of critical damping (Hua after eq. 12)."""
    x_a_m: float = 5.0
    """Centre of the lateral added mass forward of G (Table 2), eqs. (7)-(8)."""
    hh_over_de: float = 0.81
    """Depth ratio H_h/d_e of the hull lateral force (eq. 14)."""
    deck_length_m: float = 113.0
    """Length of the G-deck box for the ``box`` water formula [C]."""
    deck_freeboard_m: float = 1.11
    """G-deck height above the waterline (load-line freeboard, Sheen inquiry)."""

    @property
    def tan_trim(self) -> float:
        """Trim angle tangent, tan(alpha) = trim / L (by the head)."""
        return self.trim_by_head_m / self.length_m

    @property
    def og_m(self) -> float:
        """Height of G above the waterline, OG = KG - d (eq. 14)."""
        return self.kg_m - self.draught_m

    @property
    def weight_n(self) -> float:
        """Ship weight W = m g without deck water (MODEL.md §3.5)."""
        return self.mass_kg * self.gravity_m_s2


@dataclass(frozen=True)
class HullDerivatives:
    """
    Nondimensional hull derivatives of eqs. (6), (9)-(11) (Hua Table 2, MODEL.md §5.2).

    Forces are on 1/2 rho L d V^2, moments on 1/2 rho L^2 d V^2; beta and r' in rad,
    except the heel-coupling slopes, which are per degree of |heel| (Hirano Fig. 2).
    """

    resistance_x_h0: float = 0.023
    y_beta: float = 0.274
    y_r: float = 0.071
    y_beta_beta: float = 0.61
    y_beta_r: float = -0.05
    y_r_r: float = -0.0248
    n_beta: float = 0.09
    n_r: float = -0.0407
    n_r_r: float = -0.0427
    n_beta_beta_r: float = -0.133
    n_beta_r_r: float = 0.019
    n_phi: float = -0.0076
    kappa_beta_per_deg: float = 0.03
    kappa_r_per_deg: float = -0.0425
    shallow_water_factor: float = 1.2
    """Factor on Y'_beta and N'_beta in shallow water, h about 2d (Runs 6 and 12)."""


@dataclass(frozen=True)
class RudderParticulars:
    """MMG rudder model data (Hirano §2.5, MODEL.md §3.4); HOFE's are not published [C]."""

    area_m2: float = 12.72
    """L d / 56.5, the area ratio of Hirano's ship A."""
    aspect_ratio: float = 1.35
    thrust_deduction_t_r: float = 0.25
    hull_interaction_a_h: float = 0.176
    """Kijima: 0.627 C_b - 0.153."""
    x_h_over_length: float = -0.45
    x_r_over_length: float = -0.5
    l_r_over_length: float = -1.0
    flow_straightening_gamma_r: float = 0.48
    z_r_m: float = 6.88
    """Depth of the rudder force below G, KG - d/2."""
    max_angle_rad: float = math.radians(35.0)
    max_rate_rad_s: float = math.radians(2.3)
    servo_time_constant_s: float = 0.2
    """Steering-gear time constant inside the rate limit [C]."""

    @property
    def lift_slope_f_alpha(self) -> float:
        """Fujii's normal-force slope f_alpha = 6.13 Lambda / (Lambda + 2.25)."""
        return 6.13 * self.aspect_ratio / (self.aspect_ratio + 2.25)


@dataclass(frozen=True)
class ModelOptions:
    """The ambiguous readings of MODEL.md §8, one field each; defaults are the reference."""

    water_formula: str = 'eq16'
    """'eq16' hexahedron (Hua's), 'eq15' tetrahedron, 'box' exact flat deck."""
    g_g_m: Optional[float] = None
    """G_g of eqs. (15)/(16) in m; None = -ship.deck_freeboard_m = -1.11 m (the reference:
    added-buoyancy couple, MODEL.md §3.6); +2.92 (G above deck) and 0 are alternatives."""
    cosphi_in_kw: bool = True
    """Multiply the bracket of eqs. (15)/(16) by cos(phi) (needed for a moment)."""
    gz_curve: str = 'smooth'
    turning_force: str = 'lift'
    """K_turn = -Z_h Y_h0 ('lift'), -Z_h (Y_h0 - m_x u r) ('steady') or -Z_h Y_h, eq. (7)."""
    heel_coupling: str = 'clip'
    """N'_r heel ratio clipped at 0 ('clip'), unclipped ('linear'), or both kappa terms
    evaluated at min(|heel|, heel_cap) with the N'_r ratio clipped ('cap')."""
    heel_cap_rad: float = math.radians(15.0)
    """|heel| cap of the kappa terms for heel_coupling='cap' (Hirano's data span)."""
    rudder_inflow: bool = False
    """MMG inflow angle at the rudder; False gives no rudder force at delta = 0."""
    xa_centripetal_terms: bool = False
    """Add +m_y x_a r^2 (surge) and -m_y x_a u r (yaw): consistent added mass."""
    shallow_water: bool = False
    resistance_speed: str = 'V'
    """Speed squared in eq. (6): 'V' = sqrt(u^2 + v^2) or 'u'."""
    ingress_latch_speed: str = 'V'
    """Speed the ingress latch compares with 0.9 times its own value at the start: V or u."""
    jzz_scales_with_izz: bool = False
    """Run 7: scale J_zz with the changed I_zz instead of keeping it fixed."""
    ingress_momentum_drag: float = 0.0
    """Surge drag c q u of the inflowing water accelerated to the ship's speed [C]:
    1 if it enters at rest, 0 (reference) as Hua, whose ingress durations it shortens."""


@dataclass(frozen=True)
class ModelConfig:
    """Everything the equations of motion need."""

    ship: ShipParticulars = field(default_factory=ShipParticulars)
    hull: HullDerivatives = field(default_factory=HullDerivatives)
    rudder: RudderParticulars = field(default_factory=RudderParticulars)
    options: ModelOptions = field(default_factory=ModelOptions)

    def __post_init__(self) -> None:
        """Reject option values outside their sets."""
        choices = (
            ('water_formula', WATER_FORMULAS), ('gz_curve', GZ_CURVES),
            ('turning_force', TURNING_FORCES), ('heel_coupling', HEEL_COUPLINGS),
            ('resistance_speed', SPEED_MEASURES), ('ingress_latch_speed', SPEED_MEASURES),
        )
        for name, allowed in choices:
            value = getattr(self.options, name)
            if value not in allowed:
                raise ValueError(f'options.{name} = {value!r}: expected one of {allowed}')
