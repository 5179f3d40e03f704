"""
Static equilibrium of the heeled ship with water on G deck (MODEL.md §3.6, Hua §3 Run 1).

The equilibrium heel balances the water moment against the intact restoring moment,
m_w g lever(m_w, phi) = W GZ(phi); the static capacity is the largest water mass for
which such an equilibrium exists below the vanishing angle (Hua: 'about 750 tonnes').
Heels are magnitudes (the problem is symmetric).
"""

import math
from typing import Optional

from herald_sim.model.deck_water import DeckWater
from herald_sim.model.hydrostatics import gz_m, VANISHING_ANGLE_RAD
from herald_sim.model.particulars import ModelConfig
import numpy as np

GRID_POINTS = 1200
SMALLEST_HEEL_RAD = 1e-5


def heeling_margin_n_m(config: ModelConfig, water: DeckWater, water_kg: float,
                       heel_rad: float) -> float:
    """Return K_w - W GZ at a heel (N m); > 0 means the water heels her further."""
    ship = config.ship
    return (water.moment_n_m(water_kg, heel_rad)
            - ship.weight_n * gz_m(heel_rad, ship.gm_m, config.options.gz_curve))


def static_heel_rad(config: ModelConfig, water_kg: float) -> Optional[float]:
    """
    Return the static heel (rad) with ``water_kg`` on G deck, or None if she capsizes.

    0 when the upright ship is stable (little water); otherwise the first heel where
    the margin turns from heeling to righting, refined by bisection.
    """
    water = DeckWater.from_config(config)
    grid = np.linspace(SMALLEST_HEEL_RAD, VANISHING_ANGLE_RAD, GRID_POINTS)
    margins = [heeling_margin_n_m(config, water, water_kg, a) for a in grid]
    if margins[0] <= 0.0:
        return 0.0
    for low, high, m_high in zip(grid[:-1], grid[1:], margins[1:]):
        if m_high <= 0.0:
            for _ in range(60):
                middle = 0.5 * (low + high)
                if heeling_margin_n_m(config, water, water_kg, middle) > 0.0:
                    low = middle
                else:
                    high = middle
            return float(0.5 * (low + high))
    return None


def static_capacity_kg(config: ModelConfig, upper_kg: float = 3.0e6,
                       tolerance_kg: float = 100.0) -> float:
    """Return the largest water mass (kg) with a static equilibrium, by bisection."""
    low, high = 0.0, upper_kg
    if static_heel_rad(config, high) is not None:
        return math.inf
    while high - low > tolerance_kg:
        middle = 0.5 * (low + high)
        if static_heel_rad(config, middle) is None:
            high = middle
        else:
            low = middle
    return low
