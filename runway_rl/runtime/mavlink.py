"""MAVLink 2 over UDP (``pymavlink``, common dialect; optional extra ``runway_rl[mavlink]``).

The ground station is system 255, component 190, on one UDP socket; each vehicle is its own
system id. Each datagram is parsed on its own (a fresh parser, so a truncated packet
cannot corrupt the next one) and may hold several messages. Used: ``LOCAL_POSITION_NED``,
``HEARTBEAT`` (vehicles) and ``SET_POSITION_TARGET_LOCAL_NED`` in ``MAV_FRAME_LOCAL_NED``
(ground). Other messages, also those with ids the common dialect does not know (e.g.
ArduPilot's own), are ordinary traffic: dropped, counted in ``ignored``.
Bad CRC, framing or truncation decode to ``BadPacket("malformed", ...)``.
"""

from __future__ import annotations

from runway_rl.runtime.transport import (
    AUTOPILOT_COMPID,
    GCS_COMPID,
    GCS_SYSID,
    MAV_FRAME_LOCAL_NED,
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

MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC = 2, 0


def dialect():
    """pymavlink's common MAVLink 2 dialect (imported on first use)."""
    try:
        from pymavlink.dialects.v20 import common
    except ImportError:
        raise ImportError("transport=mavlink needs pymavlink: "
                          "pip install 'runway_rl[mavlink]'") from None
    return common


class _Codec:
    """Encoder of one system/component, and a per-datagram decoder."""

    def __init__(self, sysid: int, compid: int):
        self.m = dialect()
        self.enc = self.m.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.ignored = 0

    def decode(self, data: bytes, count_ignored: bool = True) -> list[Message]:
        """The messages of one datagram; its bad bytes, if any, as one BadPacket. Messages
        the ground station does not use are counted in ``ignored`` (unless count_ignored
        is false)."""
        parser = self.m.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        parser.robust_parsing = True
        try:
            msgs = parser.parse_buffer(data) or []
        except Exception as err:  # noqa: BLE001 - pymavlink raises bare MAVError/struct errors
            return [BadPacket("malformed", f"MAVLink: {err}")]
        out: list[Message] = []
        bad: list[str] = []
        for msg in msgs:
            kind = msg.get_type()
            if kind == "BAD_DATA":
                bad.append(str(msg.reason))
            elif kind == "LOCAL_POSITION_NED":
                out.append(VehicleState(msg.get_srcSystem(), int(msg.time_boot_ms),
                                        (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz)))
            elif kind == "HEARTBEAT":
                out.append(Heartbeat(msg.get_srcSystem(), int(msg.system_status),
                                     int(msg.base_mode)))
            elif kind == "SET_POSITION_TARGET_LOCAL_NED":
                out.append(Setpoint(int(msg.target_system), int(msg.time_boot_ms),
                                    int(msg.type_mask), (msg.afx, msg.afy, msg.afz), msg.z))
            elif count_ignored:
                self.ignored += 1
        if parser.buf_len() > 0:
            bad.append(f"{parser.buf_len()} bytes left over (truncated packet)")
        if bad:  # one bad datagram, however many bad chunks it holds
            more = f" (+{len(bad) - 1} more)" if len(bad) > 1 else ""
            out.append(BadPacket("malformed", f"MAVLink: {bad[0]}{more}"))
        return out


def _pack_setpoint(enc, sp: Setpoint) -> bytes:
    """SET_POSITION_TARGET_LOCAL_NED bytes of ``sp`` from encoder ``enc`` (its sequence
    number advances)."""
    msg = enc.set_position_target_local_ned_encode(
        sp.time_ms & 0xFFFFFFFF, sp.target, AUTOPILOT_COMPID, MAV_FRAME_LOCAL_NED,
        sp.type_mask, 0.0, 0.0, sp.down, 0.0, 0.0, 0.0, *sp.accel, 0.0, 0.0)
    return msg.pack(enc)


class MavlinkGroundLink:
    """Ground station socket bound to host:port (port 0: ephemeral)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0):
        self.codec = _Codec(GCS_SYSID, GCS_COMPID)
        self.sock = udp_socket(host, port)
        self.address: Address = self.sock.getsockname()
        self.recent = RecentTraffic()
        self._scratch = _Codec(GCS_SYSID, GCS_COMPID).enc  # warm-up packs: own sequence

    @property
    def ignored(self) -> int:
        return self.codec.ignored

    def receive(self) -> list[tuple[Message, Address]]:
        out = []
        for data, addr in self.recent.drain(self.sock):
            out.extend((msg, addr) for msg in self.codec.decode(data))
        return out

    def send(self, setpoint: Setpoint, addr: Address, copies: int = 1) -> None:
        self.recent.tx = setpoint
        for _ in range(copies):  # each packed anew: its own sequence number
            send_to(self.sock, _pack_setpoint(self.codec.enc, setpoint), addr)

    def warm(self) -> None:
        """Run the receive and send code without effect (the loop's prewarm): decode the last
        datagrams (not counting what they hold that is ignored), pack the last setpoint with a
        scratch encoder (the link's sequence numbers untouched), peek at the socket."""
        for data in self.recent.rx:
            self.codec.decode(data, count_ignored=False)
        if self.recent.tx is not None:
            _pack_setpoint(self._scratch, self.recent.tx)
        peek(self.sock)

    def send_raw(self, data: bytes, addr: Address) -> None:
        send_to(self.sock, data, addr)

    def close(self) -> None:
        self.sock.close()


class MavlinkVehicleLink:
    """Vehicle ``sysid`` (component 1) on its own socket, sending to the ground station."""

    def __init__(self, sysid: int, ground: Address, host: str = "127.0.0.1", port: int = 0):
        self.sysid, self.ground = int(sysid), tuple(ground)
        self.codec = _Codec(self.sysid, AUTOPILOT_COMPID)
        self.sock = udp_socket(host, port)
        self.address: Address = self.sock.getsockname()

    def send_state(self, s: VehicleState) -> None:
        a = self.codec.enc
        msg = a.local_position_ned_encode(s.time_ms & 0xFFFFFFFF, *s.pos, *s.vel)
        send_to(self.sock, msg.pack(a), self.ground)

    def send_heartbeat(self, hb: Heartbeat) -> None:
        a = self.codec.enc
        msg = a.heartbeat_encode(MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC, hb.base_mode, 0,
                                 hb.system_status)
        send_to(self.sock, msg.pack(a), self.ground)

    def send_raw(self, data: bytes) -> None:
        send_to(self.sock, data, self.ground)

    def receive(self) -> list[Message]:
        out = []
        for data, _ in drain(self.sock):
            for msg in self.codec.decode(data):
                if isinstance(msg, Setpoint) and msg.target not in (0, self.sysid):
                    continue  # for another vehicle
                out.append(msg)
        return out

    def close(self) -> None:
        self.sock.close()


__all__ = ["MavlinkGroundLink", "MavlinkVehicleLink", "dialect"]
