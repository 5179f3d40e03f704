"""The options beyond MODEL.md §8: each changes exactly the term it names, by its formula."""

import dataclasses
import math

from herald_sim.model.deck_water import DeckWater
from herald_sim.model.dynamics import Inputs, ShipDynamics, U
from herald_sim.model.hydrostatics import lateral_force_depth_m
from herald_sim.model.particulars import ModelConfig, ModelOptions
import pytest

# A heeled, turning state with water on deck: u, v, r, phi, p, psi, x0, y0, m_w, delta.
STATE = [8.5, -1.2, 0.04, -0.45, -0.02, 0.6, 100.0, 40.0, 3.5e5, 0.0]
INPUTS = Inputs(0.0, 0.67, 8000.0)


def dynamics(**options) -> ShipDynamics:
    """Return the dynamics of the reference configuration with some options changed."""
    return ShipDynamics(ModelConfig(options=ModelOptions(**options)))


def test_steady_turning_force_adds_the_centripetal_added_mass_term():
    """'steady': K_turn = -Z_h (Y_h0 - m_x u r), i.e. lift's plus Z_h m_x u r."""
    config = ModelConfig()
    ship = config.ship
    lift = dynamics().loads(STATE, INPUTS)
    steady = dynamics(turning_force='steady').loads(STATE, INPUTS)
    z_h = lateral_force_depth_m(STATE[3], ship.og_m, ship.draught_m, ship.breadth_m,
                                ship.hh_over_de)
    m_x = ship.mx_over_m * ship.mass_kg
    expected = lift.roll_turning + z_h * m_x * STATE[0] * STATE[2]
    assert steady.roll_turning == pytest.approx(expected, rel=1e-12)
    assert steady.roll_water == lift.roll_water


@pytest.mark.parametrize('drag', [0.3, 1.0])
def test_ingress_momentum_drag_decelerates_by_c_q_u(drag):
    """X gains -c q u, so du/dt falls by c q u / (m + m_x); nothing else changes."""
    ship = ModelConfig().ship
    base = dynamics().derivatives(STATE, INPUTS)
    dragged = dynamics(ingress_momentum_drag=drag).derivatives(STATE, INPUTS)
    expected = drag * INPUTS.ingress_kg_s * STATE[U] / (ship.mass_kg * (1 + ship.mx_over_m))
    assert base[U] - dragged[U] == pytest.approx(expected, rel=1e-9)
    assert base[1:] == dragged[1:]


def test_cap_above_the_heel_equals_clip():
    """With the cap above |heel| the 'cap' reading is the clipped one (no N'_r reversal)."""
    state = list(STATE)
    state[3] = math.radians(-30.0)   # kappa_r |phi| = -1.275: clipped at -1
    capped = dynamics(heel_coupling='cap', heel_cap_rad=math.radians(40.0))
    assert capped.derivatives(state, INPUTS) == dynamics().derivatives(state, INPUTS)
    assert dynamics(heel_coupling='linear').derivatives(state, INPUTS)[2] != pytest.approx(
        dynamics().derivatives(state, INPUTS)[2])


def test_g_g_defaults_to_minus_the_deck_freeboard():
    """G_g = None follows ship.deck_freeboard_m; an explicit G_g is used as given."""
    config = ModelConfig()
    assert DeckWater.from_config(config).g_g_m == -1.11
    ship = dataclasses.replace(config.ship, deck_freeboard_m=1.5)
    higher = dataclasses.replace(config, ship=ship)
    assert DeckWater.from_config(higher).g_g_m == -1.5
    explicit = dataclasses.replace(config, options=ModelOptions(g_g_m=2.92))
    assert DeckWater.from_config(explicit).g_g_m == 2.92
