"""Static equilibria from ``herald_sim.model.statics`` against MODEL.md §9 and the balance."""

import math

from herald_sim.model.deck_water import DeckWater
from herald_sim.model.particulars import ModelConfig, ModelOptions
from herald_sim.model.statics import heeling_margin_n_m, static_capacity_kg, static_heel_rad
import pytest

REFERENCE = ModelConfig()
# MODEL.md §9: static heel (deg) for 100 ... 700 t with the reference reading.
STATIC_HEEL_DEG = {100: 3.3, 200: 7.2, 300: 11.2, 400: 15.2, 500: 19.2, 600: 23.0, 700: 26.9}


@pytest.mark.parametrize('tonnes, heel_deg', sorted(STATIC_HEEL_DEG.items()))
def test_reference_static_heel(tonnes, heel_deg):
    """The reference reading's static heels are those of MODEL.md §9 (±0.3°)."""
    heel = static_heel_rad(REFERENCE, tonnes * 1000.0)
    assert math.degrees(heel) == pytest.approx(heel_deg, abs=0.3)


def test_reference_capacity():
    """Static capacity 794 t (MODEL.md §3.6), within Hua's 'about 750 tonnes' band 750-800."""
    capacity_t = static_capacity_kg(REFERENCE) / 1000.0
    assert capacity_t == pytest.approx(794.0, abs=3.0)
    assert static_heel_rad(REFERENCE, (capacity_t + 5.0) * 1000.0) is None


def test_little_water_keeps_her_upright():
    """Below the free-surface threshold (about 31 t for eq. 16) the upright ship is stable."""
    assert static_heel_rad(REFERENCE, 20e3) == 0.0
    assert static_heel_rad(REFERENCE, 40e3) > 0.0


@pytest.mark.parametrize('formula', ['eq16', 'eq15', 'box'])
@pytest.mark.parametrize('tonnes', [100, 400, 700])
def test_equilibrium_is_a_stable_balance(formula, tonnes):
    """At the static heel K_w = W GZ to 1e-6 of W GM, and the balance is stable."""
    config = ModelConfig(options=ModelOptions(water_formula=formula))
    water = DeckWater.from_config(config)
    mass = tonnes * 1000.0
    heel = static_heel_rad(config, mass)
    scale = config.ship.weight_n * config.ship.gm_m
    assert abs(heeling_margin_n_m(config, water, mass, heel)) < 1e-6 * scale
    assert heeling_margin_n_m(config, water, mass, heel - 0.01) > 0.0
    assert heeling_margin_n_m(config, water, mass, heel + 0.01) < 0.0
