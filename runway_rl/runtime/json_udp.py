"""Plain JSON over UDP: one JSON object per datagram, MAVLink's message and field names.

Vehicle -> ground::

    {"msg": "LOCAL_POSITION_NED", "sysid": 1, "time_boot_ms": 2400,
     "x": 10.0, "y": -2.0, "z": -10.0, "vx": 1.0, "vy": 0.0, "vz": 0.0}     # m, m/s NED
    {"msg": "HEARTBEAT", "sysid": 1, "system_status": 4, "base_mode": 136}

Ground -> vehicle::

    {"msg": "SET_POSITION_TARGET_LOCAL_NED", "sysid": 255, "target_system": 1,
     "time_boot_ms": 2400, "type_mask": 3135, "afx": 0.5, "afy": -1.0, "afz": 0.0,
     "z": -10.0}                                                           # m/s², m

Anything else (not UTF-8 JSON, not an object, an unknown "msg", a missing or non-numeric
field, over 4 KiB) decodes to a ``BadPacket``.
"""

from __future__ import annotations

import json
import math

from runway_rl.runtime.transport import (
    GCS_SYSID,
    Address,
    BadPacket,
    Heartbeat,
    Message,
    Setpoint,
    VehicleState,
    drain,
    send_to,
    udp_socket,
)

MAX_JSON = 4096  # bytes
_STATE = ("x", "y", "z", "vx", "vy", "vz")
_SETPOINT = ("afx", "afy", "afz")


def _number(d: dict, key: str) -> float:
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(f"field {key!r} must be a number (got {type(v).__name__})")
    return float(v)


def _integer(d: dict, key: str, lo: int, hi: int) -> int:
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise TypeError(f"field {key!r} must be an integer in [{lo}, {hi}] (got {v!r})")
    return v


def decode(data: bytes) -> Message:
    """One datagram -> a message, or a BadPacket naming what is wrong."""
    if len(data) > MAX_JSON:
        return BadPacket("malformed", f"datagram of {len(data)} bytes > {MAX_JSON}")
    try:
        d = json.loads(data)
    except (ValueError, RecursionError) as err:  # UnicodeDecodeError is a ValueError
        return BadPacket("malformed", f"not JSON: {err}")
    if not isinstance(d, dict):
        return BadPacket("malformed", f"not a JSON object: {type(d).__name__}")
    kind = d.get("msg")
    try:
        if kind == "LOCAL_POSITION_NED":
            x, y, z, vx, vy, vz = (_number(d, k) for k in _STATE)
            return VehicleState(_integer(d, "sysid", 1, 255),
                                _integer(d, "time_boot_ms", 0, 2**32 - 1),
                                (x, y, z), (vx, vy, vz))
        if kind == "HEARTBEAT":
            return Heartbeat(_integer(d, "sysid", 1, 255), _integer(d, "system_status", 0, 8),
                             _integer(d, "base_mode", 0, 255))
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            acc = tuple(_number(d, k) for k in _SETPOINT)
            down = _number(d, "z") if "z" in d else 0.0
            return Setpoint(_integer(d, "target_system", 0, 255),
                            _integer(d, "time_boot_ms", 0, 2**32 - 1),
                            _integer(d, "type_mask", 0, 65535), acc, down)
    except KeyError as err:
        return BadPacket("malformed", f"{kind}: missing field {err}")
    except TypeError as err:
        return BadPacket("malformed", f"{kind}: {err}")
    return BadPacket("unsupported", f"unknown msg {kind!r}")


# one encoder for every packet: json.dumps with non-default arguments builds a new one per call
_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=True)


def _dumps(d: dict) -> bytes:
    return _ENCODER.encode(d).encode()


def encode_state(s: VehicleState) -> bytes:
    return _dumps({"msg": "LOCAL_POSITION_NED", "sysid": s.sysid, "time_boot_ms": s.time_ms,
                   "x": s.pos[0], "y": s.pos[1], "z": s.pos[2],
                   "vx": s.vel[0], "vy": s.vel[1], "vz": s.vel[2]})


def encode_heartbeat(h: Heartbeat) -> bytes:
    return _dumps({"msg": "HEARTBEAT", "sysid": h.sysid, "system_status": h.system_status,
                   "base_mode": h.base_mode})


def encode_setpoint(p: Setpoint) -> bytes:
    acc = [0.0 if not math.isfinite(a) else a for a in p.accel]
    return _dumps({"msg": "SET_POSITION_TARGET_LOCAL_NED", "sysid": GCS_SYSID,
                   "target_system": p.target, "time_boot_ms": p.time_ms,
                   "type_mask": p.type_mask, "afx": acc[0], "afy": acc[1], "afz": acc[2],
                   "z": p.down})


class JsonGroundLink:
    """Ground station socket bound to host:port (port 0: ephemeral)."""

    ignored = 0  # JSON vehicles send nothing the ground station does not use

    def __init__(self, host: str = "127.0.0.1", port: int = 0):
        self.sock = udp_socket(host, port)
        self.address: Address = self.sock.getsockname()

    def receive(self) -> list[tuple[Message, Address]]:
        return [(decode(data), addr) for data, addr in drain(self.sock)]

    def send(self, setpoint: Setpoint, addr: Address) -> None:
        send_to(self.sock, encode_setpoint(setpoint), addr)

    def send_raw(self, data: bytes, addr: Address) -> None:
        send_to(self.sock, data, addr)

    def close(self) -> None:
        self.sock.close()


class JsonVehicleLink:
    """One vehicle's socket (bound to host:port), sending to the ground station."""

    def __init__(self, sysid: int, ground: Address, host: str = "127.0.0.1", port: int = 0):
        self.sysid, self.ground = int(sysid), tuple(ground)
        self.sock = udp_socket(host, port)
        self.address: Address = self.sock.getsockname()

    def send_state(self, state: VehicleState) -> None:
        send_to(self.sock, encode_state(state), self.ground)

    def send_heartbeat(self, hb: Heartbeat) -> None:
        send_to(self.sock, encode_heartbeat(hb), self.ground)

    def send_raw(self, data: bytes) -> None:
        send_to(self.sock, data, self.ground)

    def receive(self) -> list[Message]:
        out = []
        for data, _ in drain(self.sock):
            msg = decode(data)
            if isinstance(msg, Setpoint) and msg.target not in (0, self.sysid):
                continue  # for another vehicle
            out.append(msg)
        return out

    def close(self) -> None:
        self.sock.close()


__all__ = ["JsonGroundLink", "JsonVehicleLink", "decode", "encode_heartbeat",
           "encode_setpoint", "encode_state"]
