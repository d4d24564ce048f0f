"""Both tension controllers track the experiments of Fig. 3.16/3.18 on the rig; the
optimal controller's RMS error is the lower in each (thesis 3.6.2); the boundary layer
of (3.26) reduces the compensator's chattering."""
import pytest

from ubhand_bringup import tension_scenarios as rig
from ubhand_description.models import three_mass as tm

P = tm.ThreeMassParams()


@pytest.fixture(scope="module")
def runs():
    controllers = {
        "compensator": rig.friction_compensator(P),
        "compensator_layer": rig.friction_compensator(P, boundary_layer=0.2),
        "optimal": rig.optimal_controller(P),
    }
    return {(name, scenario): rig.run(controller, scenario, P)
            for name, controller in controllers.items() for scenario in rig.SCENARIOS}


@pytest.mark.parametrize("scenario", list(rig.SCENARIOS))
def test_both_controllers_track_and_the_optimal_one_tracks_better(runs, scenario):
    optimal = runs["optimal", scenario].rms_error
    for compensator in ("compensator", "compensator_layer"):
        other = runs[compensator, scenario].rms_error
        assert other < 1.0                       # bounded, within 1 N RMS of 2-8 N
        assert optimal < other, (scenario, compensator, optimal, other)


def test_the_boundary_layer_reduces_chattering():
    plain = rig.run(rig.friction_compensator(P), "sine", P)
    layered = rig.run(rig.friction_compensator(P, boundary_layer=1.0), "sine", P)
    assert layered.chattering < 0.5 * plain.chattering
    assert layered.rms_error < plain.rms_error


def test_the_thesis_pseudo_inverse_setpoint_would_leave_a_large_static_error():
    controller = rig.optimal_controller(P)
    assert controller.pseudo_inverse_static_gain < 0.5
    assert all(pole.real < 0 for pole in controller.closed_loop_poles)
    assert all(pole.real < 0 for pole in controller.observer_poles)
