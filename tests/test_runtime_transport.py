"""JSON/UDP and MAVLink links over 127.0.0.1: round trips, and what bad datagrams become."""

from __future__ import annotations

import time

import pytest

from runway_rl.runtime import json_udp
from runway_rl.runtime.transport import (
    TYPE_MASK_ACCEL,
    TYPE_MASK_HOLD,
    BadPacket,
    Heartbeat,
    Setpoint,
    VehicleState,
    make_ground_link,
    make_vehicle_link,
    parse_address,
)


def _wait(receive, n=1, timeout=2.0):
    out, t_end = [], time.monotonic() + timeout
    while len(out) < n and time.monotonic() < t_end:
        out += receive()
    return out


@pytest.fixture(params=["json", "mavlink"])
def links(request):
    if request.param == "mavlink":
        pytest.importorskip("pymavlink")
    ground = make_ground_link(request.param)
    veh = make_vehicle_link(request.param, 7, ground.address)
    other = make_vehicle_link(request.param, 8, ground.address)
    yield request.param, ground, veh, other
    for link in (ground, veh, other):
        link.close()


def test_state_heartbeat_setpoint_round_trip(links):
    _kind, ground, veh, _other = links
    veh.send_state(VehicleState(7, 2400, (10.5, -2.25, -10.0), (1.5, 0.25, 0.0)))
    veh.send_heartbeat(Heartbeat(7, 4, 136))
    got = _wait(ground.receive, 2)
    assert [type(m) for m, _ in got] == [VehicleState, Heartbeat]
    (s, addr), (hb, _) = got
    assert addr == veh.address  # commands go back where the packets came from
    assert (s.sysid, s.time_ms, s.pos, s.vel) == (7, 2400, (10.5, -2.25, -10.0), (1.5, 0.25, 0.0))
    assert (hb.sysid, hb.system_status, hb.base_mode) == (7, 4, 136)
    assert not hb.failsafe and not hb.landed
    ground.send(Setpoint(7, 2400, TYPE_MASK_ACCEL, (0.5, -1.25, 0.0), -10.0), veh.address)
    ground.send(Setpoint(8, 2400, TYPE_MASK_HOLD), veh.address)  # not for vehicle 7
    (sp,) = _wait(veh.receive, 1)
    assert _wait(veh.receive, 1, timeout=0.1) == []
    assert (sp.target, sp.type_mask, sp.accel, sp.down) == (7, TYPE_MASK_ACCEL, (0.5, -1.25, 0.0),
                                                            -10.0)
    assert not sp.hold


@pytest.mark.parametrize("kind", ["json", "mavlink"])
def test_link_warm_reads_and_sends_nothing(kind):
    """The prewarm's ``warm``: a waiting datagram stays for the next receive, nothing is sent,
    no counter or MAVLink sequence number moves."""
    if kind == "mavlink":
        pytest.importorskip("pymavlink")
    ground = make_ground_link(kind)
    veh = make_vehicle_link(kind, 7, ground.address)
    try:
        ground.warm()  # nothing heard yet: no error
        veh.send_state(VehicleState(7, 100, (1.0, 2.0, -10.0), (0.0, 0.0, 0.0)))
        assert len(_wait(ground.receive, 1)) == 1
        ground.send(Setpoint(7, 100, TYPE_MASK_ACCEL, (0.5, 0.0, 0.0), -10.0), veh.address)
        assert len(_wait(veh.receive, 1)) == 1
        veh.send_state(VehicleState(7, 300, (1.5, 2.0, -10.0), (0.0, 0.0, 0.0)))
        time.sleep(0.05)
        seq = getattr(getattr(ground, "codec", None), "enc", None)
        seq = None if seq is None else seq.seq
        ignored = ground.ignored
        for _ in range(3):
            ground.warm()
        assert ground.ignored == ignored
        if seq is not None:
            assert ground.codec.enc.seq == seq
        (msg, _), = _wait(ground.receive, 1)
        assert msg.time_ms == 300  # peeked at, not consumed
        assert _wait(veh.receive, 1, timeout=0.1) == []  # the warm-up sent nothing
    finally:
        ground.close()
        veh.close()


def test_heartbeat_states():
    assert Heartbeat(1, 6, 136).failsafe  # emergency
    assert Heartbeat(1, 3, 0).landed and Heartbeat(1, 4, 0).landed  # standby / disarmed
    assert not Heartbeat(1, 4, 128).landed


@pytest.mark.parametrize("data, reason, words", [
    (b"\xff\xfe garbage", "malformed", "not JSON"),
    (b"[1, 2]", "malformed", "not a JSON object"),
    (b"[" * 3000, "malformed", "not JSON"),
    (b'{"msg": "LOCAL_POSITION_NED", "sysid": 1}', "malformed", "missing field"),
    ((b'{"msg": "LOCAL_POSITION_NED", "sysid": 1, "time_boot_ms": 5, "x": "1", "y": 0, '
     b'"z": 0, "vx": 0, "vy": 0, "vz": 0}'), "malformed", "'x' must be a number"),
    (b'{"msg": "HEARTBEAT", "sysid": 1, "system_status": 99, "base_mode": 0}', "malformed",
     "system_status"),
    (b'{"msg": "HEARTBEAT", "sysid": true, "system_status": 4, "base_mode": 0}', "malformed",
     "sysid"),
    (b'{"msg": "PARAM_SET"}', "unsupported", "PARAM_SET"),
    (b'{"msg": "HEARTBEAT", "pad": "' + b"x" * 5000 + b'"}', "malformed", "bytes"),
    # an integer too large for a float (it raised OverflowError out of the loop's receive)
    ((b'{"msg": "LOCAL_POSITION_NED", "sysid": 1, "time_boot_ms": 5, "x": 1' + b"0" * 400
      + b', "y": 0, "z": 0, "vx": 0, "vy": 0, "vz": 0}'), "malformed", "'x' is out of range"),
    ((b'{"msg": "LOCAL_POSITION_NED", "sysid": 1, "time_boot_ms": 5, "x": 0, "y": false, '
      b'"z": 0, "vx": 0, "vy": 0, "vz": 0}'), "malformed", "'y' must be a number"),
    (b'{"msg": "HEARTBEAT", "sysid": 1, "system_status": 1' + b"0" * 400 + b', "base_mode": 0}',
     "malformed", "system_status"),
])
def test_bad_json_datagrams_decode_to_a_named_bad_packet(data, reason, words):
    msg = json_udp.decode(data)
    assert isinstance(msg, BadPacket) and msg.reason == reason and words in msg.detail


def test_bad_field_values_are_quoted_short():
    msg = json_udp.decode(b'{"msg": "HEARTBEAT", "sysid": 1, "system_status": 4, "base_mode": 9'
                          + b"9" * 3000 + b"}")
    assert isinstance(msg, BadPacket) and len(msg.detail) < 200


@pytest.mark.parametrize("accel, down, target", [
    ((0.5123456789, -1.0, 0.0), -10.0, 3), ((0.0, 0.0, 0.0), 0.0, 0), ((-0.0, 1e-300, 3), -7, 255),
    ((float("nan"), float("inf"), -float("inf")), 12.25, 1), ((1 / 3, 2e22, -1e-7), float("nan"), 9),
])
def test_setpoint_bytes_are_the_json_encoders(accel, down, target):
    """The formatted setpoint is byte for byte what json.dumps writes for the same dict."""
    import json
    import math

    sp = Setpoint(target, 123456, 3135, accel, down)
    acc = [0.0 if not math.isfinite(a) else a for a in accel]
    want = json.dumps({"msg": "SET_POSITION_TARGET_LOCAL_NED", "sysid": 255,
                       "target_system": target, "time_boot_ms": 123456, "type_mask": 3135,
                       "afx": acc[0], "afy": acc[1], "afz": acc[2], "z": down},
                      separators=(",", ":")).encode()
    got = json_udp.encode_setpoint(sp)
    assert got == want
    back = json_udp.decode(got)
    assert isinstance(back, Setpoint) and back.target == target


def test_json_nan_survives_decoding_for_the_fleet_to_count():
    msg = json_udp.decode(b'{"msg": "LOCAL_POSITION_NED", "sysid": 1, "time_boot_ms": 5, '
                          b'"x": NaN, "y": 0, "z": 0, "vx": 1e999, "vy": 0, "vz": 0}')
    assert isinstance(msg, VehicleState) and msg.pos[0] != msg.pos[0] and msg.vel[0] > 1e308


def test_mavlink_bad_datagrams_and_other_traffic():
    pytest.importorskip("pymavlink")
    from pymavlink.dialects.v20 import common

    from runway_rl.runtime.mavlink import _Codec

    codec = _Codec(255, 190)
    mav = common.MAVLink(None, srcSystem=3, srcComponent=1)
    good = mav.local_position_ned_encode(100, 1.0, 2.0, -10.0, 0.5, 0.0, 0.0).pack(mav)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    attitude = mav.attitude_encode(100, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0).pack(mav)
    assert [m.reason for m in codec.decode(bytes(bad_crc))] == ["malformed"]
    assert [m.reason for m in codec.decode(good[:20])] == ["malformed"]  # truncated
    assert all(isinstance(m, BadPacket) for m in codec.decode(b"\x00\x01junk" * 3))
    assert codec.decode(attitude) == [] and codec.ignored == 1  # ordinary traffic
    two = codec.decode(good + good)  # several messages in one datagram
    assert [type(m) for m in two] == [VehicleState, VehicleState] and two[0].sysid == 3


def test_type_masks_and_states_match_pymavlink():
    pytest.importorskip("pymavlink")
    from pymavlink.dialects.v20 import common as m

    ignore = {k: getattr(m, f"POSITION_TARGET_TYPEMASK_{k}_IGNORE")
              for k in ("X", "Y", "Z", "VX", "VY", "VZ", "AX", "AY", "AZ", "YAW", "YAW_RATE")}
    assert TYPE_MASK_ACCEL == sum(ignore[k] for k in ("X", "Y", "Z", "VX", "VY", "VZ", "YAW",
                                                      "YAW_RATE"))
    assert TYPE_MASK_HOLD == sum(ignore[k] for k in ("X", "Y", "Z", "AX", "AY", "AZ", "YAW",
                                                     "YAW_RATE"))
    assert Heartbeat(1, m.MAV_STATE_FLIGHT_TERMINATION, 128).failsafe
    assert Heartbeat(1, m.MAV_STATE_STANDBY, 128).landed


@pytest.mark.parametrize("text", ["localhost", "1.2.3.4:", ":80", "h:99999", "h:x"])
def test_bad_addresses_are_refused(text):
    with pytest.raises(ValueError, match="listen must be host:port"):
        parse_address(text, "listen")
    assert parse_address("127.0.0.1:0") == ("127.0.0.1", 0)


def test_unknown_transport_is_refused():
    with pytest.raises(ValueError, match="transport must be 'json' or 'mavlink'"):
        make_ground_link("zmq")
