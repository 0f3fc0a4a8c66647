"""`airship-gs sitl --mavlink URL [--preset mk2] [--wind SPEED FROM] ...`: the simulated airship
as a MAVLink vehicle, in real time, until interrupted (or for --duration seconds)."""

from __future__ import annotations

import argparse
import gc
import re
import signal
import sys
import threading

from sim.params import PRESETS
from sim.sensors import SENSOR_MODELS
from telemetry.mavlink.link import signing_key
from telemetry.mavlink.mission import DEFAULT_ORIGIN

DEFAULT_URL = "udpout:127.0.0.1:14550"
# argparse takes a word starting with "-" for an option unless it is a plain negative number: here one
# starting with "-" and a digit is a value too, e.g. a southern latitude in `--origin -35.36,149.16,584`
NEGATIVE_VALUE = re.compile(r"^-\.?\d")


def _origin(text: str) -> tuple[float, float, float]:
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON,ALT in degrees and metres, got {text!r}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise argparse.ArgumentTypeError(f"latitude/longitude out of range: {text!r}")
    return lat, lon, alt


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("sitl", help="run the simulated airship as a MAVLink vehicle",
                              description=__doc__)
    p._negative_number_matcher = NEGATIVE_VALUE  # noqa: SLF001 - see NEGATIVE_VALUE
    p.add_argument("--mavlink", default=DEFAULT_URL, metavar="URL",
                   help=f"pymavlink URL: udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT or a serial "
                        f"device (default {DEFAULT_URL}, where a ground station listens)")
    p.add_argument("--baud", type=int, default=57600, help="serial baud rate")
    p.add_argument("--preset", default="mk2", help=f"airship parameter preset: {', '.join(PRESETS)}, or one "
                                                   f"saved in $AIRSHIP_GS_DATA_DIR/presets (default ./data/presets)")
    p.add_argument("--wind", nargs=2, type=float, default=(0.0, 0.0), metavar=("SPEED", "FROM"),
                   help="steady wind: speed [m/s] and the direction it blows from [deg]")
    p.add_argument("--gust", type=float, default=0.0, metavar="SIGMA", help="gust intensity [m/s]")
    p.add_argument("--sensors", default="ideal", choices=SENSOR_MODELS, help="sensor model")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--origin", type=_origin, default=DEFAULT_ORIGIN, metavar="LAT,LON,ALT",
                   help="geodetic origin of the local NED frame")
    p.add_argument("--sysid", type=int, default=1, help="MAVLink system id of the vehicle (1-250)")
    p.add_argument("--signing-key", metavar="SECRET",
                   help="MAVLink 2 signing: passphrase or 64 hex digits; unsigned commands are then refused")
    p.add_argument("--no-guidance", action="store_true",
                   help="a vehicle without guidance: refuses mode waypoint and mission uploads, flies the "
                        "ground station's SET_POSITION_TARGET_LOCAL_NED / SET_ATTITUDE_TARGET in closed_loop")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from flight.sitl import SitlVehicle

    if not 1 <= args.sysid <= 250:
        sys.stderr.write(f"airship-gs sitl: error: --sysid must be 1-250, got {args.sysid}\n")
        return 2
    speed, from_deg = args.wind
    if speed < 0:
        sys.stderr.write(f"airship-gs sitl: error: --wind speed must be >= 0, got {speed:g}\n")
        return 2
    from flight.presets import PresetError, resolve

    try:
        preset, params = resolve(args.preset)
    except PresetError as exc:
        sys.stderr.write(f"airship-gs sitl: error: {exc}\n")
        return 2
    try:
        vehicle = SitlVehicle(args.mavlink, preset=preset, params=params, wind_speed_mps=speed,
                              wind_from_deg=from_deg, gust_sigma_mps=args.gust, sensors=args.sensors, seed=args.seed,
                              origin=args.origin, system=args.sysid,
                              secret_key=signing_key(args.signing_key) if args.signing_key else None,
                              guidance=not args.no_guidance)
    except (OSError, ValueError) as exc:
        sys.stderr.write(f"airship-gs sitl: error: {args.mavlink}: {exc}\n")
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    kind = "without guidance" if args.no_guidance else "with guidance"
    print(f"SITL airship (MAVLink system {args.sysid}, {kind}) on {args.mavlink}", flush=True)
    gc.freeze()  # start-up's objects out of the collector's full passes (see Runtime._freeze_when_warm)
    try:
        vehicle.run(stop, args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.close()
        print(f"SITL stopped after {vehicle.flight.t:.1f} s; link: {vehicle.endpoint.status()}; "
              f"setpoints: {vehicle.setpoint_counts()}", flush=True)
    return 0
