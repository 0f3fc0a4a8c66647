"""The airship's modes on MAVLink: custom_mode numbered so that pymavlink's airship table (ArduPilot
Blimp's, which MAVProxy shows) names each for what it does, HOLD while the airship holds on its own,
AVAILABLE_MODES and CURRENT_MODE with each mode's own name, and the ground station commanding and
decoding both this numbering and the older vehicles' one (by AUTOPILOT_VERSION, or configured)."""

from __future__ import annotations

import threading
import time

import pytest

from telemetry.mavlink.decoder import SampleDecoder
from telemetry.mavlink.dialect import (
    DIALECT,
    HOLD_MODE,
    LEGACY_MODES,
    MODES,
    flight_sw_version,
    mavlink,
    mavutil,
    mode_number,
)
from telemetry.mavlink.encoder import TelemetryStreamer, available_modes
from telemetry.mavlink.link import MavlinkLink
from telemetry.mavlink.mission import waypoint_items
from tests.waiting import wait_until

from .conftest import ORIGIN, StandInVehicle, circle_sample, free_udp_port, running_sitl

M = mavlink
BLIMP_NAMES = {"idle": "LAND", "manual": "MANUAL", "closed_loop": "VELOCITY", "waypoint": "AUTO"}


def test_pymavlinks_airship_table_names_each_mode_for_what_it_does():
    table = mavutil.mode_mapping_bynumber(M.MAV_TYPE_AIRSHIP)
    assert {name: table[number] for number, name in MODES.items() if name != "frozen"} == BLIMP_NAMES
    assert table[HOLD_MODE] == "HOLD"
    assert mode_number("frozen") not in table  # a number of its own: no borrowed name
    assert mavutil.mode_mapping_byname(M.MAV_TYPE_AIRSHIP)["AUTO"] == mode_number("waypoint")  # `mode AUTO`


def _heartbeat(custom_mode: int) -> object:
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_AIRSHIP, M.MAV_AUTOPILOT_GENERIC,
                                       M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode, M.MAV_STATE_ACTIVE, 3)


def _version(flight_sw: int) -> object:
    return M.MAVLink_autopilot_version_message(0, flight_sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)


def _decoded_modes(decoder: SampleDecoder, messages: list) -> list[str]:
    vehicle = M.MAVLink(None, srcSystem=1, srcComponent=1)
    modes = []
    for msg in messages:
        decoder.feed(M.MAVLink(None).decode(bytearray(msg.pack(vehicle))))
        if msg.get_type() == "HEARTBEAT":
            modes.append(decoder.sample["mode"])
    return modes


@pytest.mark.parametrize("flight_sw, table", [(flight_sw_version(), MODES), (0, LEGACY_MODES),
                                              (flight_sw_version((0, 1, 9)), LEGACY_MODES)],
                         ids=["this-version", "announced-none", "older-version"])
def test_the_decoder_reads_each_numbering_by_the_announced_version(flight_sw, table):
    decoder = SampleDecoder()
    numbers = list(table)
    modes = _decoded_modes(decoder, [_heartbeat(0), _version(flight_sw)] + [_heartbeat(n) for n in numbers])
    assert modes == ["idle"] + list(table.values())
    assert decoder.mode_numbering == ("blimp" if table is MODES else "legacy")


def test_an_older_vehicle_is_read_by_its_legacy_numbers_before_its_version_comes():
    decoder = SampleDecoder()
    assert _decoded_modes(decoder, [_heartbeat(0), _heartbeat(4), _heartbeat(3)]) == ["idle", "waypoint", "frozen"]
    assert decoder.modes["numbering"] == "legacy" and decoder.modes["by"] == "custom_mode"


def test_a_configured_numbering_wins_over_the_version():
    decoder = SampleDecoder(mode_numbering="legacy")
    assert _decoded_modes(decoder, [_version(flight_sw_version()), _heartbeat(4)]) == ["waypoint"]
    with pytest.raises(ValueError, match="mode_numbering: expected one of blimp, legacy, got 'new'"):
        SampleDecoder(mode_numbering="new")


def test_hold_is_read_as_the_mode_the_vehicle_holds_in():
    decoder = SampleDecoder()
    current = M.MAVLink_current_mode_message(M.MAV_STANDARD_MODE_NON_STANDARD, HOLD_MODE, mode_number("closed_loop"))
    modes = _decoded_modes(decoder, [_heartbeat(mode_number("waypoint")), _heartbeat(HOLD_MODE),  # hover after it
                                     current, _heartbeat(HOLD_MODE)])  # a failsafe hold in closed_loop
    assert modes == ["waypoint", "waypoint", "closed_loop"]
    assert decoder.modes["holding"] and decoder.modes["intended_custom_mode"] == mode_number("closed_loop")
    assert _decoded_modes(SampleDecoder(), [_heartbeat(HOLD_MODE)]) == ["hold"]  # nothing else known


def test_another_vehicles_mode_is_pymavlinks_name_or_its_available_modes_name():
    decoder = SampleDecoder()
    rover = M.MAVLink_heartbeat_message(M.MAV_TYPE_GROUND_ROVER, M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                        M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 99, M.MAV_STATE_ACTIVE, 3)
    named = M.MAVLink_available_modes_message(2, 2, M.MAV_STANDARD_MODE_NON_STANDARD, 99, 0, b"Survey")
    hold = M.MAVLink_heartbeat_message(M.MAV_TYPE_GROUND_ROVER, M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                       M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, M.MAV_STATE_ACTIVE, 3)
    assert _decoded_modes(decoder, [rover, named, rover, hold]) == ["other:Mode(99)", "other:Survey", "other:HOLD"]
    assert decoder.modes["available"] == {99: "Survey"}


def test_available_modes_carry_each_modes_own_name_and_standard_mode():
    modes = available_modes(["idle", "manual", "closed_loop", "waypoint", "frozen", "hold"])
    assert [(m.mode_index, m.number_modes, m.custom_mode, m.mode_name) for m in modes] == [
        (1, 6, 0, "Idle"), (2, 6, 1, "Manual"), (3, 6, 2, "Closed loop"), (4, 6, 5, "Waypoint"),
        (5, 6, 100, "Frozen"), (6, 6, 6, "Hold")]
    assert [m.standard_mode for m in modes] == [0, 0, 0, M.MAV_STANDARD_MODE_MISSION, 0, 0]
    assert modes[5].properties == M.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
    assert [m.mode_name for m in available_modes(["idle", "frozen"], 2)] == ["Frozen"]
    assert available_modes(["idle"], 2) == []


def test_current_mode_at_half_a_hertz_and_in_the_tick_the_mode_changes():
    streamer = TelemetryStreamer(origin=ORIGIN)
    sent = []
    for tick in range(300):
        sample = circle_sample(tick * 0.02, "closed_loop")
        sample["holding"] = 120 <= tick < 130
        sent += [(tick, m) for m in streamer.messages(sample, tick) if m.get_type() in ("CURRENT_MODE", "HEARTBEAT")]
    current = [(tick, m.custom_mode, m.intended_custom_mode) for tick, m in sent if m.get_type() == "CURRENT_MODE"]
    assert current == [(0, 2, 2), (100, 2, 2), (120, 6, 2), (130, 2, 2), (200, 2, 2)]
    heartbeats = [(tick, m.custom_mode) for tick, m in sent if m.get_type() == "HEARTBEAT"]
    assert heartbeats == [(0, 2), (50, 2), (100, 2), (150, 2), (200, 2), (250, 2)]


@pytest.fixture
def sitl_gcs():
    """The real SitlVehicle in real time on its own thread, and a pymavlink ground station (development
    dialect) listening on 127.0.0.1."""
    with running_sitl(ORIGIN, heartbeat_timeout_s=120) as pair:  # numba compiles the kernels when none are built
        yield pair


def _command(gcs, command: int, *params: float) -> int:
    gcs.mav.command_long_send(1, 1, command, 0, *(list(params) + [0.0] * 7)[:7])
    ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=20, condition=f"COMMAND_ACK.command=={command}")
    assert ack is not None, f"no COMMAND_ACK for command {command}"
    return ack.result


def _heartbeat_mode(gcs, custom_mode: int):
    return gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=60,  # a mode's first tick may compile
                          condition=f"HEARTBEAT.custom_mode=={custom_mode}")


def test_the_sitl_answers_available_modes_and_flies_mode_auto(sitl_gcs):
    vehicle, gcs = sitl_gcs
    gcs.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_AVAILABLE_MODES, 0, 0, 0, 0, 0, 0)
    names = {}
    while len(names) < 6:
        msg = gcs.recv_match(type="AVAILABLE_MODES", blocking=True, timeout=20)
        assert msg is not None, f"AVAILABLE_MODES so far: {names}"
        names[msg.custom_mode] = msg.mode_name
    assert names == {0: "Idle", 1: "Manual", 2: "Closed loop", 5: "Waypoint", 100: "Frozen", 6: "Hold"}
    auto = mavutil.mode_mapping_byname(M.MAV_TYPE_AIRSHIP)["AUTO"]
    assert _command(gcs, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, auto) == M.MAV_RESULT_DENIED  # no mission
    items = waypoint_items([[3.0, 0.0, -2.0], [40.0, 0.0, -2.0]], ORIGIN)
    gcs.mav.mission_count_send(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION)
    for _ in items:
        request = gcs.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST"], blocking=True, timeout=20)
        gcs.mav.send(items[request.seq].message(1, 1))
    assert gcs.recv_match(type="MISSION_ACK", blocking=True, timeout=20).type == M.MAV_MISSION_ACCEPTED
    assert _command(gcs, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, auto) == M.MAV_RESULT_ACCEPTED
    heartbeat = _heartbeat_mode(gcs, auto)
    assert heartbeat is not None and mavutil.mode_string_v10(heartbeat) == "AUTO"
    current = gcs.recv_match(type="CURRENT_MODE", blocking=True, timeout=20)
    assert (current.standard_mode, current.custom_mode) == (M.MAV_STANDARD_MODE_MISSION, auto)
    gcs.mav.set_mode_send(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode_number("frozen"))  # SET_MODE
    text = gcs.recv_match(type="STATUSTEXT", blocking=True, timeout=20, condition="'Frozen' in STATUSTEXT.text")
    assert text is not None and text.text == "Mode Frozen (custom_mode 100)"
    heartbeat = _heartbeat_mode(gcs, 100)
    assert heartbeat is not None and mavutil.mode_string_v10(heartbeat) == "Mode(100)"
    assert _command(gcs, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, HOLD_MODE) == M.MAV_RESULT_DENIED


def test_the_setpoint_failsafe_is_a_hold_in_closed_loop(sitl_gcs):
    vehicle, gcs = sitl_gcs
    assert _command(gcs, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                    mode_number("closed_loop")) == M.MAV_RESULT_ACCEPTED
    mask = 0xFFF & ~M.POSITION_TARGET_TYPEMASK_Z_IGNORE
    gcs.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_BODY_OFFSET_NED, mask,
                                               0, 0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0)  # one setpoint, then silence
    current = gcs.recv_match(type="CURRENT_MODE", blocking=True, timeout=60,
                             condition=f"CURRENT_MODE.custom_mode=={HOLD_MODE}")
    assert current is not None and current.intended_custom_mode == mode_number("closed_loop")
    heartbeat = _heartbeat_mode(gcs, HOLD_MODE)
    assert heartbeat is not None and mavutil.mode_string_v10(heartbeat) == "HOLD"
    assert vehicle.controller.mode == "closed_loop" and vehicle.controller.failsafe


class LegacyVehicle:
    """A vehicle of an older version (before 0.2.0), by hand with pymavlink on a real UDP link: its
    HEARTBEAT numbers the modes LEGACY_MODES, its AUTOPILOT_VERSION announces no version (0), as it did,
    and it takes MAV_CMD_DO_SET_MODE by its own numbers; `answers_version=False`: it ignores the request."""

    def __init__(self, url: str, *, answers_version: bool = True) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=1, source_component=1, dialect=DIALECT)
        self.custom_mode = 0
        self.commanded: list[int] = []
        self.answers_version = answers_version
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        next_heartbeat = 0.0
        while not self._stop.is_set():
            if time.monotonic() >= next_heartbeat:
                next_heartbeat = time.monotonic() + 0.1
                self.conn.mav.send(_heartbeat(self.custom_mode))
            msg = self.conn.recv_match(type="COMMAND_LONG", blocking=True, timeout=0.05)
            if msg is None:
                continue
            result = M.MAV_RESULT_ACCEPTED
            if msg.command == M.MAV_CMD_DO_SET_MODE and int(msg.param2) in LEGACY_MODES:
                self.commanded.append(int(msg.param2))
                self.custom_mode = int(msg.param2)
            elif msg.command == M.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                if not self.answers_version:
                    continue
                self.conn.mav.send(_version(0))
            else:
                result = M.MAV_RESULT_UNSUPPORTED if msg.command != M.MAV_CMD_DO_SET_MODE else M.MAV_RESULT_DENIED
            self.conn.mav.command_ack_send(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def __enter__(self) -> LegacyVehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.conn.close()


@pytest.mark.parametrize("answers_version, configured", [(True, None), (False, "legacy")],
                         ids=["by-its-version", "configured"])
def test_the_link_commands_and_reads_an_older_vehicle_in_its_numbering(answers_version, configured):
    port = free_udp_port()
    samples: list[dict] = []
    link = MavlinkLink(f"udpin:127.0.0.1:{port}", origin=ORIGIN, mode_numbering=configured,
                       on_sample=samples.append)
    with link, LegacyVehicle(f"udpout:127.0.0.1:{port}", answers_version=answers_version) as vehicle:
        wait_until(lambda: link.link_ok, 20, "the link up")
        link.set_mode("waypoint")
        link.set_mode("frozen")
        assert vehicle.commanded == [4, 3]
        wait_until(lambda: link.decoder.sample["mode"] == "frozen", 10, "the older vehicle's frozen read back")
        assert link.status()["modes"]["numbering"] == "legacy"


def test_the_link_commands_and_reads_this_versions_numbering(udp_pair):
    vehicle_url, gcs_url = udp_pair
    vehicle = StandInVehicle(vehicle_url).start()
    try:
        with MavlinkLink(gcs_url, origin=ORIGIN) as link:
            wait_until(lambda: link.link_ok, 20, "the link up")
            link.set_mode("waypoint")
            assert vehicle.mode == "waypoint"
            wait_until(lambda: link.decoder.sample["mode"] == "waypoint", 10, "waypoint read back")
            modes = wait_until(lambda: (m := link.status()["modes"])["available"] and m["name"] and m, 10,
                               "AVAILABLE_MODES' names in the link's status")
            assert (modes["numbering"], modes["by"], modes["custom_mode"]) == ("blimp", "version", 5)
            assert modes["name"] == "Waypoint" and modes["available"]["100"] == "Frozen"
    finally:
        vehicle.stop()
