"""Vehicle sources the runtime can fly: each is a `VehicleSource` built from its session request.

A source is registered in `SOURCES` under the name POST /api/session uses (`"source": "sim"`), with the
pydantic model of its request and a factory. A live source (MAVLink) registers itself the same way.
"""

from __future__ import annotations

from typing import Any

from server.sources.base import SourceSpec, VehicleSource
from server.sources.mavlink import MAVLINK_SPEC, mavlink_spec
from server.sources.sim import SIM_SPEC, sim_spec

SOURCES: dict[str, SourceSpec] = {SIM_SPEC.name: SIM_SPEC, MAVLINK_SPEC.name: MAVLINK_SPEC}


def configured_sources(settings: Any) -> dict[str, SourceSpec]:
    """The sources with the server's settings applied (MAVLink: .tlog folder, geodetic origin;
    the simulator: the saved presets' folder)."""
    return {**SOURCES, "sim": sim_spec(settings.data_dir / "presets"),
            "mavlink": mavlink_spec(settings.data_dir / "tlogs", settings.origin())}


__all__ = ["SOURCES", "SourceSpec", "VehicleSource", "configured_sources"]
