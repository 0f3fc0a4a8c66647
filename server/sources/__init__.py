"""Vehicle sources the runtime can fly: each is a `VehicleSource` built from its session request.

A source is registered in `SOURCES` under the name POST /api/session uses (`"source": "sim"`), with the
pydantic model of its request and a factory. A live source (MAVLink) registers itself the same way.
"""

from __future__ import annotations

from server.sources.base import SourceSpec, VehicleSource
from server.sources.sim import SIM_SPEC

SOURCES: dict[str, SourceSpec] = {SIM_SPEC.name: SIM_SPEC}

__all__ = ["SOURCES", "SourceSpec", "VehicleSource"]
