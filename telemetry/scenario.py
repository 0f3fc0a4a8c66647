"""Scenario documents (shared/spec/scenario-format.md): strict models and `load_scenario`.

A scenario fully describes a headless flight: preset and parameter overrides, controller gain
overrides, sensors, wind, initial state and a timeline of phases (plus, our addition, the wind
ranges of Monte Carlo runs). Everything is validated
before anything runs, against the limits of the controller that flies it (its setpoint ranges,
gain and guidance checks, the parameters' thrust_max); `load_scenario` raises `ScenarioError`
whose message is one line naming the key path and the problem, e.g.
``phases[1].thrust_n: expected 4 values, got 3``.
Angles are in degrees here, as in the file; the runner converts them.
"""

from __future__ import annotations

import bisect
import math
from typing import Annotated, Any, Literal, Union

from pydantic import AfterValidator, BeforeValidator, Field, ValidationError, model_validator
from pydantic_core import PydanticCustomError

from control.controller import HISTORY_S, SETPOINT_RANGE
from control.gains import GainSet
from control.guidance import GuidanceConfig
from sim.params import PRESETS, ParamError, load_params
from sim.plant import initial_state
from telemetry.documents import (
    GuidanceSettings,
    NonNegativeFloat,
    PositiveFloat,
    StrictModel,
    Waypoints,
    describe_validation_error,
    describe_value,
    fixed_list,
    loads_json,
    rule_error,
)
from telemetry.geofence import Geofence

MAX_DURATION_S = 86_400.0
"""Longest scenario accepted (one day), a guard against runaway runs."""
DEFAULT_DT_S = 0.02
MIN_DT_S = 0.001
"""Shortest controller/log period accepted (1 kHz, the controller being designed for 50 Hz):
the frozen mode's command history holds a minute of ticks."""
MAX_TICKS = round(MAX_DURATION_S / DEFAULT_DT_S)
"""Most ticks a scenario may have (the longest one at the default period): the log of
`simulate` holds every tick in memory (54 columns of 8 bytes: 1.9 GB at this limit)."""
SEED_MAX = 2**63 - 1
"""The native sensor kernels take the seed as a signed 64-bit integer."""

ServoAngle = Annotated[float, Field(ge=-90, le=90)]
ThrustList = fixed_list(NonNegativeFloat, 4)
ServoList = fixed_list(ServoAngle, 4)


class ScenarioError(ValueError):
    """A scenario that cannot be run; str() is one line naming the key path and the problem."""


class _Phase(StrictModel):
    at_s: NonNegativeFloat


class IdlePhase(_Phase):
    """Thrusters off."""

    mode: Literal["idle"]


class ManualPhase(_Phase):
    """Open loop: fixed thrust and servo angle per thruster."""

    mode: Literal["manual"]
    thrust_n: ThrustList
    servo_deg: ServoList


def _setpoint(key: str, unit: Any = float) -> Any:
    """A setpoint within the controller's range for its SI setpoint `key`, given in `unit`
    (math.degrees for the angles in degrees)."""
    lo, hi = SETPOINT_RANGE[key]
    return Annotated[float, Field(ge=unit(lo), le=unit(hi))] | None


RollDeg, PitchDeg = _setpoint("roll_rad", math.degrees), _setpoint("pitch_rad", math.degrees)
YawDeg, YawRateDps = _setpoint("yaw_rad", math.degrees), _setpoint("yaw_rate_rps", math.degrees)
SpeedMps, HeightM = _setpoint("u_mps"), _setpoint("height_m")


class Setpoints(StrictModel):
    """Low-level controller setpoints; a missing one keeps its last value."""

    roll_deg: RollDeg = None
    pitch_deg: PitchDeg = None
    yaw_deg: YawDeg = None
    u_mps: SpeedMps = None
    height_m: HeightM = None
    yaw_rate_dps: YawRateDps = None

    @model_validator(mode="after")
    def _one_yaw_loop(self) -> Setpoints:
        if self.yaw_deg is not None and self.yaw_rate_dps is not None:
            raise PydanticCustomError(
                "yaw_loop", "give yaw_deg or yaw_rate_dps (the yaw-rate loop), not both")
        return self


class ClosedLoopPhase(_Phase):
    """The low-level controller tracks `setpoints`."""

    mode: Literal["closed_loop"]
    setpoints: Setpoints = Setpoints()


class FrozenPhase(_Phase):
    """Hold each thruster at its average command over the last `average_s` (sec 4.2.7-4.2.8)."""

    mode: Literal["frozen"]
    average_s: PositiveFloat
    servo_deg: ServoList | None = None


class WaypointPhase(_Phase, GuidanceSettings):
    """The high-level controller flies `waypoints`; `hlc` overrides its gains by name; the guidance
    enforces `geofence` (NED metres about the origin: telemetry.geofence.Geofence) when given."""

    mode: Literal["waypoint"]
    waypoints: Waypoints
    hlc: dict[str, float] = {}
    geofence: Geofence | None = None

    def guidance_update(self) -> dict[str, Any]:
        """The update of the controller's guidance settings (GuidanceConfig) this phase makes."""
        return {"law": self.guidance, **self.hlc,
                **self.model_dump(include={"u_d_mps", "switch_radius_m"}, exclude_none=True)}


Phase = Annotated[Union[IdlePhase, ManualPhase, ClosedLoopPhase, FrozenPhase, WaypointPhase],
                  Field(discriminator="mode")]
MODES = frozenset({"idle", "manual", "closed_loop", "frozen", "waypoint"})


def _check_mode_types(phases: Any) -> Any:
    """A mode that is not a string is named by its type (the tagged union would show 3 as '3')."""
    for i, phase in enumerate(phases if isinstance(phases, list) else []):
        mode = phase.get("mode") if isinstance(phase, dict) else None
        if mode is not None and not isinstance(mode, str):
            raise rule_error(f"phases[{i}].mode", f"must be a string, got {describe_value(mode)}")
    return phases


class Gust(StrictModel):
    """Seeded low-altitude Dryden turbulence of intensity `sigma_mps`."""

    model: Literal["dryden"]
    sigma_mps: NonNegativeFloat


class Wind(StrictModel):
    """Steady wind (meteorological from-direction) plus optional turbulence."""

    speed_mps: NonNegativeFloat = 0.0
    from_deg: float = 0.0
    gust: Gust | None = None


def _range(item: Any) -> Any:
    """A [lo, hi] pair with lo <= hi."""

    def ordered(value: list[float]) -> tuple[float, float]:
        if value[0] > value[1]:
            raise ValueError(f"expected [lo, hi] with lo <= hi, got {value}")
        return value[0], value[1]

    return Annotated[fixed_list(item, 2), AfterValidator(ordered)]


class MonteCarloRanges(StrictModel):
    """Uniform ranges `airship-gs montecarlo` draws each run's wind from (this project's
    addition to the format; `simulate` ignores it). A range left out holds the `wind` value;
    the command's --wind-speed, --wind-from and --gust override these."""

    wind_speed_mps: _range(NonNegativeFloat) | None = None
    wind_from_deg: _range(float) | None = None
    gust_sigma_mps: _range(NonNegativeFloat) | None = None


class Initial(StrictModel):
    """Initial state fields of the log (the rest 0); `height_m` or `down_m`, not both."""

    north_m: float | None = None
    east_m: float | None = None
    height_m: NonNegativeFloat | None = None
    down_m: Annotated[float, Field(le=0)] | None = None
    roll_deg: Annotated[float, Field(ge=-180, le=180)] | None = None
    pitch_deg: Annotated[float, Field(ge=-90, le=90)] | None = None
    yaw_deg: float | None = None
    u_mps: float | None = None
    v_mps: float | None = None
    w_mps: float | None = None
    p_dps: float | None = None
    q_dps: float | None = None
    r_dps: float | None = None
    thrust1_n: NonNegativeFloat | None = None
    thrust2_n: NonNegativeFloat | None = None
    thrust3_n: NonNegativeFloat | None = None
    thrust4_n: NonNegativeFloat | None = None
    servo1_deg: ServoAngle | None = None
    servo2_deg: ServoAngle | None = None
    servo3_deg: ServoAngle | None = None
    servo4_deg: ServoAngle | None = None

    @model_validator(mode="after")
    def _one_height(self) -> Initial:
        if self.height_m is not None and self.down_m is not None:
            raise PydanticCustomError("height_and_down", "give height_m or down_m, not both")
        return self

    def given(self) -> dict[str, float]:
        """The fields the document sets, with `height_m` stated as `down_m`."""
        values = self.model_dump(exclude_none=True)
        if "height_m" in values:
            values["down_m"] = -values.pop("height_m")
        return values


class LoopGains(StrictModel):
    """Overrides of one PID loop's gains, in the thesis' units (Table 3-1)."""

    P: NonNegativeFloat | None = None
    I: NonNegativeFloat | None = None  # noqa: E741 - the thesis' name
    D: NonNegativeFloat | None = None


GainLoop = Literal["roll", "pitch", "yaw", "speed", "height", "yaw_rate"]


def _first_bad_number(value: Any) -> tuple[bool, Any]:
    """(True, the offending leaf) when `value` is not a finite number or nested list of them."""
    if isinstance(value, list):
        for item in value:
            bad, leaf = _first_bad_number(item)
            if bad:
                return bad, leaf
        return (not value), value
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return (not is_number or not math.isfinite(value)), value


def _check_param_value(value: Any) -> Any:
    """A parameter override is a finite number or a (nested) list of them."""
    bad, leaf = _first_bad_number(value)
    if bad:
        raise PydanticCustomError("param_value",
                                  "must be a finite number or a list of them, got {got}",
                                  {"got": describe_value(leaf)})
    return value


ParamValue = Annotated[Any, BeforeValidator(_check_param_value)]
PresetName = Literal[tuple(PRESETS)]  # type: ignore[valid-type]


def _check_seed(seed: int) -> int:
    if seed > SEED_MAX:
        raise ValueError(f"must be at most 2**63 - 1 = {SEED_MAX}, got {seed}")
    return seed


class Scenario(StrictModel):
    """One simulated flight; `phases` is a timeline, each phase lasting until the next."""

    name: str | None = None
    duration_s: Annotated[float, Field(gt=0, le=MAX_DURATION_S)]
    dt_s: Annotated[float, Field(gt=0, le=0.1)] = DEFAULT_DT_S
    seed: Annotated[int, Field(ge=0), AfterValidator(_check_seed)] = 0
    preset: PresetName = "mk2"
    params: dict[str, ParamValue] = {}
    gains: dict[GainLoop, LoopGains] = {}
    sensors: Literal["ideal", "sgps", "dgps"] = "ideal"
    wind: Wind = Wind()
    initial: Initial = Initial()
    phases: Annotated[list[Phase], BeforeValidator(_check_mode_types), Field(min_length=1)]
    montecarlo: MonteCarloRanges = MonteCarloRanges()

    @model_validator(mode="after")
    def _check_timeline_and_params(self) -> Scenario:
        if self.phases[0].at_s != 0:
            raise rule_error("phases[0].at_s",
                             f"the first phase must start at 0, got {self.phases[0].at_s:g}")
        for i in range(1, len(self.phases)):
            before, at = self.phases[i - 1].at_s, self.phases[i].at_s
            if at <= before:
                raise rule_error(f"phases[{i}].at_s", f"must be greater than phases[{i - 1}]"
                                 f".at_s ({before:g}), got {at:g}")
        last = len(self.phases) - 1
        if self.phases[last].at_s >= self.duration_s:
            raise rule_error(f"phases[{last}].at_s", f"must be less than duration_s "
                             f"({self.duration_s:g}), got {self.phases[last].at_s:g}")
        if self.dt_s < MIN_DT_S:
            raise rule_error("dt_s", f"must be >= {MIN_DT_S:g}, got {self.dt_s:g}")
        if self.duration_s / self.dt_s > MAX_TICKS:
            raise rule_error("duration_s", f"{self.duration_s:g} s at dt_s {self.dt_s:g} are "
                             f"{self.duration_s / self.dt_s:.0f} ticks, at most {MAX_TICKS} allowed")
        try:
            params = load_params(self.preset, self.params)
        except ParamError as exc:  # its message is "key: problem"
            key, _, problem = str(exc).partition(": ")
            raise rule_error(f"params.{key}", problem) from None
        try:
            initial_state(self.initial.given(), params)  # thrusts and servos the thrusters can give
        except ValueError as exc:  # its message is "initial.key: problem"
            raise rule_error(*str(exc).split(": ", 1)) from None
        self._check_against_the_controller(params.thrust_max)
        return self

    def _check_against_the_controller(self, thrust_max: float) -> None:
        """What the flight controller would refuse mid-flight: its gain, guidance, thrust and
        averaging-window limits (the setpoint ranges are the Setpoints fields' bounds)."""
        try:
            GainSet.preset().updated(self.gain_updates())
        except ValueError as exc:  # its message is "loop.term: problem"
            key, _, problem = str(exc).partition(": ")
            raise rule_error(f"gains.{key}", problem) from None
        for i, phase in enumerate(self.phases):
            where = f"phases[{i}]"
            if phase.mode == "manual":
                for j, thrust in enumerate(phase.thrust_n):
                    _check_thrust(f"{where}.thrust_n[{j}]", thrust, thrust_max)
            elif phase.mode == "frozen" and phase.average_s > HISTORY_S:
                raise rule_error(f"{where}.average_s", f"must be <= {HISTORY_S:g} (the "
                                 f"controller's command history), got {phase.average_s:g}")
            elif phase.mode == "waypoint":
                _check_guidance(where, phase)

    def gain_updates(self) -> dict[str, dict[str, float]]:
        """The gain overrides as an update of the controller's gains (`GainSet.updated`)."""
        return {loop: gains.model_dump(exclude_none=True) for loop, gains in self.gains.items()}

    def phase_index_at(self, t_s: float) -> int:
        """Index of the phase active at time `t_s` (the last one starting at or before it)."""
        starts = [phase.at_s for phase in self.phases]
        return max(bisect.bisect_right(starts, t_s) - 1, 0)

    def phase_at(self, t_s: float) -> Phase:
        """The phase active at time `t_s`."""
        return self.phases[self.phase_index_at(t_s)]


def _check_thrust(key: str, thrust: float | None, thrust_max: float) -> None:
    if thrust is not None and thrust > thrust_max:
        raise rule_error(key, f"must be <= {thrust_max:g} (params.thrust_max), got {thrust:g}")


def _check_guidance(where: str, phase: WaypointPhase) -> None:
    """A waypoint phase's guidance settings, as the controller validates them."""
    if "law" in phase.hlc:
        raise rule_error(f"{where}.hlc.law", "unknown key (the law is the phase's guidance)")
    try:
        GuidanceConfig().updated(phase.guidance_update())
    except ValidationError as exc:
        key, _, problem = describe_validation_error(exc).partition(": ")
        in_hlc = key in phase.hlc and getattr(phase, key, None) is None  # the phase's own key wins
        raise rule_error(f"{where}.hlc.{key}" if in_hlc else f"{where}.{key}", problem) from None


def parse_scenario(data: Any) -> Scenario:
    """Validate an already-parsed document; raise ScenarioError (one line) when it is bad."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(describe_validation_error(exc, MODES)) from None


def load_scenario(text: str | bytes) -> Scenario:
    """Parse and validate a scenario JSON document; raise ScenarioError (one line)."""
    try:
        data = loads_json(text)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return parse_scenario(data)
