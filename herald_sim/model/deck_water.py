"""
Heeling moment of the water on G deck, Hua eqs. (15) and (16), and the exact box.

K_w = rho g V_w * lever(V_w, phi); lever > 0 heels to starboard.  The wedge formulas
are written for phi > 0 and applied as sign(phi) * lever(|phi|): the water runs to
the low side.  Below the heel phi_t at which the wedge spans the breadth,
tan(phi_t) = sqrt(n V tan(alpha) / B^3), the water is a full-breadth layer whose
moment is the free-surface moment, linear in tan(phi) (MODEL.md §3.6 [C]).
"""

from dataclasses import dataclass
import math

from herald_sim.model import box_deck
from herald_sim.model.particulars import known, ModelConfig, resolve_derived

MAX_WATER_HEEL_RAD = math.radians(85.0)
"""The wedge formulas are valid for 0 < |phi| < 90 deg; beyond 85 deg they are held."""

WEDGE_SHAPES = {
    # formula: (centroid coefficient k, volume factor n); a = (n V tan(a)/tan^2 phi)^(1/3)
    'eq16': (4.0 ** (1.0 / 3.0) / 3.0, 4.0),   # printed 0.529: V = abc/4, centroid a/3
    'eq15': (6.0 ** (1.0 / 3.0) / 4.0, 6.0),   # printed 0.454: tetrahedron, centroid a/4
}


def wedge_lever_m(volume_m3: float, heel_rad: float, breadth_m: float, tan_trim: float,
                  g_g_m: float, formula: str = 'eq16', cosphi: bool = True) -> float:
    """
    Return the heeling lever (m) of eq. (16) or (15) with the small-heel regime.

    lever = cos(phi) [B/2 - k (V tan(alpha)/tan^2 phi)^(1/3) (1 - tan^2 phi) - G_g tan phi]
    for |phi| >= phi_t, and lever(phi_t) tan|phi| / tan(phi_t) below it.
    """
    if volume_m3 <= 0.0 or heel_rad == 0.0:
        return 0.0
    k, n = WEDGE_SHAPES[formula]
    spread = volume_m3 * tan_trim
    tan_t = math.sqrt(n * spread / breadth_m ** 3)
    tan_heel = math.tan(min(abs(heel_rad), MAX_WATER_HEEL_RAD))
    tan_eval = max(tan_heel, tan_t)
    lever = 0.5 * breadth_m - k * (spread / tan_eval ** 2) ** (1.0 / 3.0) * (1.0 - tan_eval ** 2)
    lever -= g_g_m * tan_eval
    if cosphi:
        lever /= math.sqrt(1.0 + tan_eval ** 2)
    if tan_heel < tan_t:
        lever *= tan_heel / tan_t
    return math.copysign(lever, heel_rad)


@dataclass(frozen=True)
class DeckWater:
    """The water-on-deck moment for one model configuration (formula chosen once)."""

    formula: str
    breadth_m: float
    tan_trim: float
    g_g_m: float
    cosphi: bool
    density_kg_m3: float
    gravity_m_s2: float
    deck: box_deck.BoxDeck

    @classmethod
    def from_config(cls, config: ModelConfig) -> 'DeckWater':
        """Build from the ship particulars and the water options (G_g derived if None)."""
        config = resolve_derived(config)
        ship, options = config.ship, config.options
        return cls(options.water_formula, ship.breadth_m, ship.tan_trim, known(options.g_g_m),
                   options.cosphi_in_kw, ship.water_density_kg_m3, ship.gravity_m_s2,
                   box_deck.BoxDeck(ship.deck_length_m, ship.breadth_m))

    def lever_m(self, water_kg: float, heel_rad: float) -> float:
        """Return the heeling lever (m) of the water for a mass and heel."""
        volume = water_kg / self.density_kg_m3
        if self.formula == 'box':
            if volume <= 0.0:
                return 0.0
            heel = max(-MAX_WATER_HEEL_RAD, min(MAX_WATER_HEEL_RAD, heel_rad))
            return box_deck.heeling_lever_m(volume, heel, self.tan_trim, self.deck, self.g_g_m)
        return wedge_lever_m(volume, heel_rad, self.breadth_m, self.tan_trim, self.g_g_m,
                             self.formula, self.cosphi)

    def moment_n_m(self, water_kg: float, heel_rad: float) -> float:
        """Return K_w (N m, positive heels to starboard), eq. (16)/(15)/box."""
        return water_kg * self.gravity_m_s2 * self.lever_m(water_kg, heel_rad)
