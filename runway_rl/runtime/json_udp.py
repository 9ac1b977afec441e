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
    RecentTraffic,
    Setpoint,
    VehicleState,
    drain,
    peek,
    send_to,
    udp_socket,
)

MAX_JSON = 4096  # bytes
_SETPOINT = ("afx", "afy", "afz")


def _number(d: dict, key: str) -> float:
    v = d[key]
    if type(v) is float:  # what JSON decodes to: float, int, bool, str, None, list, dict
        return v
    if type(v) is not int:
        raise TypeError(f"field {key!r} must be a number (got {type(v).__name__})")
    try:
        return float(v)
    except OverflowError:  # an integer of hundreds of digits
        raise TypeError(f"field {key!r} is out of range (an integer of {len(str(v))} "
                        "digits)") from None


def _integer(d: dict, key: str, lo: int, hi: int) -> int:
    v = d[key]
    if type(v) is not int or not lo <= v <= hi:
        raise TypeError(f"field {key!r} must be an integer in [{lo}, {hi}] "
                        f"(got {_short(v)})")
    return v


def _short(v) -> str:
    """repr of a field value, cut to 40 characters (a datagram may hold 4 KiB of digits)."""
    r = repr(v)
    return r if len(r) <= 40 else r[:37] + "..."


_DECODER = json.JSONDecoder()


def decode(data: bytes) -> Message:
    """One datagram -> a message, or a BadPacket naming what is wrong (never an exception:
    a case the checks below miss still decodes to a malformed packet)."""
    try:
        return _decode(data)
    except Exception as err:  # noqa: BLE001 (bad input must not stop the ground station)
        return BadPacket("malformed", f"undecodable ({type(err).__name__}: {_short(err)})")


def _decode(data: bytes) -> Message:
    if len(data) > MAX_JSON:
        return BadPacket("malformed", f"datagram of {len(data)} bytes > {MAX_JSON}")
    try:  # json.loads(data) without its argument checks: the same text, the same decoder
        d = _DECODER.decode(data.decode(json.detect_encoding(data), "surrogatepass"))
    except (ValueError, RecursionError) as err:  # UnicodeDecodeError is a ValueError
        return BadPacket("malformed", f"not JSON: {err}")
    if not isinstance(d, dict):
        return BadPacket("malformed", f"not a JSON object: {type(d).__name__}")
    kind = d.get("msg")
    try:
        if kind == "LOCAL_POSITION_NED":
            return VehicleState(_integer(d, "sysid", 1, 255),
                                _integer(d, "time_boot_ms", 0, 2**32 - 1),
                                (_number(d, "x"), _number(d, "y"), _number(d, "z")),
                                (_number(d, "vx"), _number(d, "vy"), _number(d, "vz")))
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


def _json_number(v) -> str:
    """A number as the JSON encoder writes it (allow_nan: NaN, Infinity, -Infinity)."""
    if type(v) is int:
        return int.__repr__(v)
    v = float(v)
    if math.isfinite(v):
        return float.__repr__(v)
    return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")


def encode_setpoint(p: Setpoint) -> bytes:
    """The ground station's packet, once per quad per tick: formatted directly (3x faster
    than the encoder on a dict), byte for byte what ``_dumps`` writes (tested);
    non-finite accelerations are sent as 0."""
    a = [0.0 if not math.isfinite(v) else v for v in p.accel]
    n = _json_number
    return (f'{{"msg":"SET_POSITION_TARGET_LOCAL_NED","sysid":{GCS_SYSID},'
            f'"target_system":{n(p.target)},"time_boot_ms":{n(p.time_ms)},'
            f'"type_mask":{n(p.type_mask)},"afx":{n(a[0])},"afy":{n(a[1])},"afz":{n(a[2])},'
            f'"z":{n(p.down)}}}').encode()


class JsonGroundLink:
    """Ground station socket bound to host:port (port 0: ephemeral)."""

    ignored = 0  # JSON vehicles send nothing the ground station does not use

    def __init__(self, host: str = "127.0.0.1", port: int = 0):
        self.sock = udp_socket(host, port)
        self.address: Address = self.sock.getsockname()
        self.recent = RecentTraffic()
        self._sent: dict = {}  # addr -> (the last setpoint sent there, its datagram)

    def receive(self) -> list[tuple[Message, Address]]:
        return [(decode(data), addr) for data, addr in self.recent.drain(self.sock)]

    def send(self, setpoint: Setpoint, addr: Address, copies: int = 1) -> None:
        """``copies`` times the same datagram; the same setpoint object sent to ``addr``
        again (the loop's later copies) reuses its datagram instead of encoding it anew."""
        self.recent.tx = setpoint
        last = self._sent.get(addr)
        if last is not None and last[0] is setpoint:
            data = last[1]
        else:
            data = encode_setpoint(setpoint)
            self._sent[addr] = (setpoint, data)
        for _ in range(copies):
            send_to(self.sock, data, addr)

    def warm(self) -> None:
        """Run the receive and send code without effect: decode the last datagrams, encode
        the last setpoint, peek at the socket (nothing is read or sent), so that the next
        tick finds it in the caches (the loop's prewarm)."""
        for data in self.recent.rx:
            decode(data)
        if self.recent.tx is not None:
            encode_setpoint(self.recent.tx)
        peek(self.sock)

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
