"""What travels between the ground station and the vehicles, and the link interface.

Three messages, named and shaped after MAVLink's (common dialect), whatever the wire:

* ``VehicleState`` (``LOCAL_POSITION_NED``): time since the vehicle booted (ms), position
  (north, east, down) m and velocity m/s in the vehicle's local NED frame;
* ``Heartbeat`` (``HEARTBEAT``): ``system_status`` (MAV_STATE) and ``base_mode`` flags;
* ``Setpoint`` (``SET_POSITION_TARGET_LOCAL_NED``): an acceleration setpoint (m/s², NED;
  ``TYPE_MASK_ACCEL``) or a hold: zero velocity (``TYPE_MASK_HOLD``).

A packet that cannot be decoded becomes a ``BadPacket`` (counted by ``FleetState``).
Links: ``GroundLink`` (the ground station's one UDP socket) and ``VehicleLink`` (one per
vehicle); ``json_udp`` and ``mavlink`` implement both. ``make_ground_link`` /
``make_vehicle_link`` pick one by name.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass
from typing import Protocol

# MAV_STATE (HEARTBEAT.system_status)
MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL = 3, 4, 5
MAV_STATE_EMERGENCY, MAV_STATE_POWEROFF, MAV_STATE_FLIGHT_TERMINATION = 6, 7, 8
FAILSAFE_STATES = frozenset({MAV_STATE_CRITICAL, MAV_STATE_EMERGENCY, MAV_STATE_POWEROFF,
                             MAV_STATE_FLIGHT_TERMINATION})
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_FRAME_LOCAL_NED = 1
# SET_POSITION_TARGET_LOCAL_NED.type_mask bits (POSITION_TARGET_TYPEMASK_*_IGNORE)
_X, _Y, _Z, _VX, _VY, _VZ, _AX, _AY, _AZ, _YAW, _YAW_RATE = (
    1, 2, 4, 8, 16, 32, 64, 128, 256, 1024, 2048)
TYPE_MASK_ACCEL = _X | _Y | _Z | _VX | _VY | _VZ | _YAW | _YAW_RATE  # 3135: afx, afy, afz
TYPE_MASK_HOLD = _X | _Y | _Z | _AX | _AY | _AZ | _YAW | _YAW_RATE  # 3527: vx = vy = vz = 0
GCS_SYSID, GCS_COMPID, AUTOPILOT_COMPID = 255, 190, 1


@dataclass(slots=True)
class VehicleState:
    """LOCAL_POSITION_NED of system ``sysid``: time_ms since boot, pos (n, e, d) m,
    vel (n, e, d) m/s."""

    sysid: int
    time_ms: int
    pos: tuple[float, float, float]
    vel: tuple[float, float, float]


@dataclass(slots=True)
class Heartbeat:
    """HEARTBEAT of system ``sysid``: system_status (MAV_STATE), base_mode (flags)."""

    sysid: int
    system_status: int
    base_mode: int

    @property
    def failsafe(self) -> bool:
        return self.system_status in FAILSAFE_STATES

    @property
    def landed(self) -> bool:
        """Standing by or disarmed: on the ground."""
        return (self.system_status == MAV_STATE_STANDBY
                or not self.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)


@dataclass(slots=True)
class Setpoint:
    """SET_POSITION_TARGET_LOCAL_NED for ``target``: accel (n, e, d) m/s² when type_mask is
    TYPE_MASK_ACCEL; a hold (zero velocity) when TYPE_MASK_HOLD. time_ms: sender's clock."""

    target: int
    time_ms: int
    type_mask: int
    accel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    down: float = 0.0  # m, NED z (informative: the quads hold their altitude)

    @property
    def hold(self) -> bool:
        return self.type_mask == TYPE_MASK_HOLD


@dataclass(slots=True)
class BadPacket:
    """A datagram that could not be decoded: reason ("malformed", "unsupported") + detail."""

    reason: str
    detail: str


Message = VehicleState | Heartbeat | Setpoint | BadPacket
Address = tuple[str, int]


class GroundLink(Protocol):
    """The ground station's side: one UDP socket for every vehicle. Optionally ``warm()``:
    run the receive and send code without effect, before a tick (``GuidanceLoop``'s
    prewarm; both links here have one, built on ``RecentTraffic`` and ``peek``)."""

    address: Address  # bound (host, port)

    def receive(self) -> list[tuple[Message, Address]]:
        """Every datagram waiting (never blocks), decoded; BadPacket where undecodable.
        Other messages a vehicle may send are dropped and counted in ``ignored``."""

    def send(self, setpoint: Setpoint, addr: Address, copies: int = 1) -> None:
        """The setpoint to ``addr``, ``copies`` times back to back (UDP is lossy)."""

    def close(self) -> None: ...


class VehicleLink(Protocol):
    """One vehicle's side: sends its state and heartbeat, receives setpoints."""

    address: Address

    def send_state(self, state: VehicleState) -> None: ...

    def send_heartbeat(self, hb: Heartbeat) -> None: ...

    def receive(self) -> list[Message]: ...

    def close(self) -> None: ...


MAX_DATAGRAM = 65535
DRAIN_LIMIT = 4096  # datagrams read per call at most (a flood cannot stall a tick)


def parse_address(text: str, what: str = "address") -> Address:
    """"host:port" -> (host, port); port 0 asks for an ephemeral port."""
    host, sep, port = str(text).rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"{what} must be host:port with a port in [0, 65535] (got {text!r})")
    return host, int(port)


def udp_socket(host: str = "127.0.0.1", port: int = 0, rcvbuf: int = 1 << 20) -> socket.socket:
    """A non-blocking UDP socket bound to (host, port) with a large receive buffer."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        raise OSError(f"cannot bind UDP {host}:{port}: {err.strerror or err}") from None
    sock.setblocking(False)
    return sock


def drain(sock: socket.socket, limit: int = DRAIN_LIMIT) -> list[tuple[bytes, Address]]:
    """Datagrams waiting on sock (up to ``limit``), without blocking."""
    out = []
    recv = sock.recvfrom
    for _ in range(limit):
        try:
            out.append(recv(MAX_DATAGRAM))
        except (BlockingIOError, InterruptedError):
            break
        except ConnectionRefusedError:  # ICMP from an earlier send to a closed port
            continue
    return out


def peek(sock: socket.socket) -> None:
    """Look at the socket without reading: a waiting datagram stays whole for the next
    ``drain`` (the ground links' warm-up runs the receive system call this way)."""
    try:
        sock.recvfrom(1, socket.MSG_PEEK)
    except OSError:  # nothing waiting (BlockingIOError), or an ICMP error queued
        pass


class RecentTraffic:
    """A ground link's last received datagrams and last sent setpoint: what its ``warm``
    decodes and encodes again, without effect, before the next tick."""

    def __init__(self):
        self.rx: list[bytes] = []
        self.tx: Setpoint | None = None

    def drain(self, sock: socket.socket) -> list[tuple[bytes, Address]]:
        """``drain(sock)``, keeping the datagrams if there were any."""
        got = drain(sock)
        if got:
            self.rx = [data for data, _ in got]
        return got


def send_to(sock: socket.socket, data: bytes, addr: Address) -> bool:
    """Send one datagram; False (never an exception) when the OS refuses it."""
    try:
        sock.sendto(data, addr)
        return True
    except OSError:
        return False


def make_ground_link(kind: str, host: str = "127.0.0.1", port: int = 0) -> GroundLink:
    """"json" or "mavlink" ground link bound to host:port."""
    if kind == "json":
        from runway_rl.runtime.json_udp import JsonGroundLink

        return JsonGroundLink(host, port)
    if kind == "mavlink":
        from runway_rl.runtime.mavlink import MavlinkGroundLink

        return MavlinkGroundLink(host, port)
    raise ValueError(f"transport must be 'json' or 'mavlink' (got {kind!r})")


def make_vehicle_link(kind: str, sysid: int, ground: Address,
                      host: str = "127.0.0.1", port: int = 0) -> VehicleLink:
    """"json" or "mavlink" link of vehicle ``sysid`` sending to the ground station."""
    if kind == "json":
        from runway_rl.runtime.json_udp import JsonVehicleLink

        return JsonVehicleLink(sysid, ground, host, port)
    if kind == "mavlink":
        from runway_rl.runtime.mavlink import MavlinkVehicleLink

        return MavlinkVehicleLink(sysid, ground, host, port)
    raise ValueError(f"transport must be 'json' or 'mavlink' (got {kind!r})")


__all__ = ["TYPE_MASK_ACCEL", "TYPE_MASK_HOLD", "BadPacket", "GroundLink", "Heartbeat",
           "Setpoint", "VehicleLink", "VehicleState", "make_ground_link", "make_vehicle_link",
           "parse_address", "udp_socket"]
