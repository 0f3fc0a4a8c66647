"""The guidance setting turn_anticipation as the MAVLink parameter HLC_TURN_ANTIC (issue 22
sec 2): named, mapped both ways, and over a real link set on the vehicle in [0, 1] and refused
outside it (the vehicle echoes the value it keeps)."""

from __future__ import annotations

import pytest

from control.guidance import GuidanceConfig
from telemetry.mavlink.link import LinkError
from telemetry.mavlink.params import PARAMS, gains_update, params_from_gains, updates_as_params

from .test_link import _linked


def test_the_parameter_maps_to_the_setting_and_back():
    assert PARAMS["HLC_TURN_ANTIC"] == ("guidance", "turn_anticipation") and len("HLC_TURN_ANTIC") <= 16
    assert gains_update("HLC_TURN_ANTIC", 0.5) == {"guidance": {"turn_anticipation": 0.5}}
    assert updates_as_params({"guidance": {"turn_anticipation": 1.0}}) == {"HLC_TURN_ANTIC": 1.0}
    assert params_from_gains({"guidance": GuidanceConfig().model_dump()})["HLC_TURN_ANTIC"] == 0.0
    with pytest.raises(ValueError, match="HLC_TURN_ANTIC"):
        gains_update("HLC_TURN_ANTIC", float("inf"))


@pytest.fixture
def linked(udp_pair, tmp_path):
    link, vehicle, samples, events = _linked(udp_pair, tmp_path)
    yield link, vehicle
    vehicle.stop()
    link.close()


def test_the_vehicle_takes_it_in_0_1_and_keeps_its_value_outside(linked):
    link, vehicle = linked
    assert link.fetch_params()["HLC_TURN_ANTIC"] == 0.0
    assert link.set_param("HLC_TURN_ANTIC", 1.0) == pytest.approx(1.0)
    assert vehicle.guidance.turn_anticipation == 1.0
    assert link.set_param("HLC_TURN_ANTIC", 0.25) == pytest.approx(0.25)
    for bad in (1.5, -0.5):
        with pytest.raises(LinkError, match="keeps 0.25"):
            link.set_param("HLC_TURN_ANTIC", bad)
    assert vehicle.guidance.turn_anticipation == 0.25
