"""Map between a vehicle's local NED frame and the runway frame.

Vehicle local NED (MAVLink ``MAV_FRAME_LOCAL_NED``): x north, y east, z down, in m (m/s,
m/s² for rates), origin at the vehicle's local (EKF) origin.

Runway frame (the env's): origin at the centre of the area, x along its length, y across
it, in m. Seen from above, y is 90° clockwise from x, so (x, y, down) is right-handed like
NED: with ``heading_deg = 0`` runway x is north and y is east.

``RunwayFrame(origin=(n0, e0), heading_deg=psi, altitude=h)``: the area's centre lies at
north n0, east e0 (m) of the local origin; its +x axis points psi degrees clockwise from
north; the quads fly at h m above the local origin (z = −h).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class RunwayFrame:
    """Vehicle local NED <-> runway frame (see module docstring). Units: m, degrees."""

    origin: tuple[float, float] = (0.0, 0.0)  # m: (north, east) of the area's centre
    heading_deg: float = 0.0  # degrees clockwise from north of the runway's +x axis
    altitude: float = 10.0  # m above the local origin (z setpoints are −altitude)

    def __post_init__(self):
        try:
            n0, e0 = (float(v) for v in self.origin)
        except (TypeError, ValueError):
            raise ValueError(f"frame.origin must be [north, east] in m "
                             f"(got {self.origin!r})") from None
        for name, v in (("origin", n0), ("origin", e0), ("heading_deg", self.heading_deg),
                        ("altitude", self.altitude)):
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ValueError(f"frame.{name} must be finite numbers "
                                 f"(got {getattr(self, name)!r})")
        object.__setattr__(self, "origin", (n0, e0))
        psi = math.radians(float(self.heading_deg))
        object.__setattr__(self, "_c", math.cos(psi))
        object.__setattr__(self, "_s", math.sin(psi))

    @classmethod
    def from_config(cls, node) -> RunwayFrame:
        """From a mapping with origin [n, e] (m), heading_deg, altitude (m)."""
        origin: Sequence[float] = tuple(node["origin"]) if node.get("origin") is not None \
            else (0.0, 0.0)
        return cls(origin=origin, heading_deg=node.get("heading_deg", 0.0),
                   altitude=node.get("altitude", 10.0))

    # positions (m)
    def ned_to_runway(self, north: float, east: float) -> tuple[float, float]:
        """Local NED position (m) -> runway (x, y) m."""
        dn, de = north - self.origin[0], east - self.origin[1]
        return dn * self._c + de * self._s, de * self._c - dn * self._s

    def runway_to_ned(self, x: float, y: float) -> tuple[float, float]:
        """Runway (x, y) m -> local NED (north, east) m."""
        return (self.origin[0] + x * self._c - y * self._s,
                self.origin[1] + x * self._s + y * self._c)

    # free vectors: velocities (m/s), accelerations (m/s²)
    def vector_to_runway(self, north: float, east: float) -> tuple[float, float]:
        """A NED vector (north, east) -> runway (x, y), same unit."""
        return north * self._c + east * self._s, east * self._c - north * self._s

    def vector_to_ned(self, x: float, y: float) -> tuple[float, float]:
        """A runway vector (x, y) -> NED (north, east), same unit."""
        return x * self._c - y * self._s, x * self._s + y * self._c

    @property
    def down(self) -> float:
        """NED z of the flight altitude, m (negative above the origin)."""
        return -float(self.altitude)

    def to_dict(self) -> dict:
        return {"origin": list(self.origin), "heading_deg": float(self.heading_deg),
                "altitude": float(self.altitude)}


__all__ = ["RunwayFrame"]
