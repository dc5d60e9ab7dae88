"""Scenario files: TOML in, validated objects out.

A scenario file has a top level (name, seed, durations) and one table per physical part.
Every default comes from :mod:`bridgesim.parameters`, so a scenario that says nothing
runs the reference study; any figure can be overridden by name. Validation is done with
pydantic (chosen over hand-written checks because it reports every bad key with its path
and the allowed range in one pass) and every model forbids unknown keys, so a typo is an
error, not a silently ignored setting.

Example::

    name = "case3"
    seed = 7
    duration_s = 600.0

    [wind]
    speed_range = [20.0, 25.0]

    [traffic]
    daily_volume = 56000
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, field_validator, model_validator

from . import mechanisms
from . import parameters as P


class ScenarioError(ValueError):
    """A scenario file or value that cannot be run; the message names the problem."""


class BridgeClosedError(ScenarioError):
    """The mean wind speed is above the closure speed: no traffic runs."""


class _Section(BaseModel):
    # strict: a number is a TOML number, a switch a TOML boolean. Lax pydantic reads
    # ``duration_s = true`` as 1 s and ``case = "3"`` as 3, so a wrong type would run as
    # some other value instead of being refused; an integer still reads as a float
    # (``duration_s = 30``), which strict mode allows.
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False, strict=True)

    @field_validator("*", mode="before")
    @classmethod
    def _arrays_as_tuples(cls, value):
        """A TOML array (a list) where the schema holds a tuple: strict mode takes only a
        tuple, and every array of a scenario is a tuple (a frozen, hashable value)."""
        return tuple(value) if isinstance(value, list) else value


Probability = Annotated[float, Field(ge=0.0, le=1.0)]


class _PerClass(_Section):
    """One value per vehicle class, read in the class-index order."""

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, c) for c in P.VEHICLE_CLASSES])


def _per_class_fields(name: str, field_type, defaults: dict) -> type[_PerClass]:
    """A :class:`_PerClass` model with one field per class of ``parameters.VEHICLE_CLASSES``.

    Parameters
    ----------
    name : str
        Name of the generated model (a base for the public class).
    field_type : type
        The type of every field, with its constraints (e.g. :data:`Probability`).
    defaults : dict
        Default value of each class, keyed by class name.

    Returns
    -------
    type
        The model class; the public model subclasses it to add its docstring and checks.
    """
    fields = {c: (field_type, defaults[c]) for c in P.VEHICLE_CLASSES}
    return create_model(name, __base__=_PerClass, __module__=__name__, **fields)


class ClassShares(_per_class_fields("_ClassShareFields", Probability, P.CLASS_SHARES)):
    """Share of each vehicle class in the demand [-]; must sum to 1."""

    @model_validator(mode="after")
    def _sums_to_one(self):
        total = sum(self.as_array())
        if abs(total - 1.0) > 1e-6:
            raise ValueError(f"class shares must sum to 1, they sum to {total:.6f}")
        return self


class SlowLaneProbability(_per_class_fields("_SlowLaneFields", Probability, P.SLOW_LANE_DEPART_PROBABILITY)):
    """Probability that a vehicle of each class departs in the slow (right) lane [-]."""


class IncidentConfig(_Section):
    """A vehicle that stops on the deck (a breakdown) for a while, then drives on.

    SUMO inserts it at ``x_m`` in the chosen lane at ``start_s`` with a stop of
    ``duration_s`` there; the traffic behind it changes lanes or queues by SUMO's own car
    following and lane changing (bridgesim.traffic.sumo). The stopped vehicle is a vehicle of the
    coupled model like any other: its weight stands on the deck.
    """

    kind: Literal["stopped_vehicle"] = "stopped_vehicle"
    direction: Literal["eastbound", "westbound"] = "eastbound"
    #: 0 the slow (right-hand) lane, 1 the fast lane
    lane: Annotated[int, Field(ge=0, le=1)] = 0
    #: front bumper of the stopped vehicle, from the west anchorage [m]
    x_m: Annotated[float, Field(ge=0.0, le=P.DECK_LENGTH_M)] = P.MIDSPAN_X_M
    #: when it stops, in the recorded window (0 = its start; the run-up is before) [s]
    start_s: Annotated[float, Field(ge=0.0, le=86_400.0)] = 0.0
    duration_s: Annotated[float, Field(gt=0.0, le=86_400.0)] = 600.0
    vclass: Literal[P.VEHICLE_CLASSES] = "truck_loaded"


class LaneClosureConfig(_Section):
    """A lane closed over a stretch for a while (road works, an incident's safety zone).

    Both directions' bridge edges are split at ``x_start_m`` and ``x_end_m`` and built
    without internal junction lanes (a network change, made only when a scenario has
    closures; bridgesim.traffic.sumo.RoadLayout), and the lane of the stretch between is
    closed to every vehicle through libsumo (``lane.setDisallowed``) from ``start_s`` for
    ``duration_s``, then opened again: the traffic merges, queues and recovers by SUMO's
    own lane changing and car following (bridgesim.traffic.sumo).
    """

    direction: Literal["eastbound", "westbound"] = "eastbound"
    #: 0 the slow (right-hand) lane, 1 the fast lane
    lane: Annotated[int, Field(ge=0, le=1)] = 0
    #: the closed stretch, from the west anchorage [m]: anywhere on the bridge edge, which
    #: runs ``NETWORK_WINDOW_MARGIN_M`` beyond each anchorage (a closure just off the deck
    #: queues the traffic back over it)
    x_start_m: Annotated[float, Field(gt=-P.NETWORK_WINDOW_MARGIN_M, lt=P.DECK_LENGTH_M + P.NETWORK_WINDOW_MARGIN_M)]
    x_end_m: Annotated[float, Field(gt=-P.NETWORK_WINDOW_MARGIN_M, lt=P.DECK_LENGTH_M + P.NETWORK_WINDOW_MARGIN_M)]
    #: when it closes, on the recorded window's clock [s]: 0 its start; negative values
    #: close it earlier, in the run-up or the traffic warm-up (a queue already there)
    start_s: Annotated[float, Field(ge=-86_400.0, le=86_400.0)] = 0.0
    duration_s: Annotated[float, Field(gt=0.0, le=86_400.0)] = 600.0

    @model_validator(mode="after")
    def _stretch(self):
        if self.x_end_m - self.x_start_m < P.MIN_CLOSURE_LENGTH_M:
            raise ValueError(
                f"x_end_m = {self.x_end_m:g} m must lie at least {P.MIN_CLOSURE_LENGTH_M:g} m beyond "
                f"x_start_m = {self.x_start_m:g} m"
            )
        return self


class TrafficConfig(_Section):
    """Demand and SUMO settings (defaults and their sources: bridgesim.parameters; bridgesim.traffic.sumo)."""

    enabled: bool = True
    daily_volume: Annotated[float, Field(ge=0.0, le=300_000.0)] = P.DAILY_VOLUME_VEH
    eastbound_share: Probability = P.EASTBOUND_SHARE
    profile: Literal["flat", "weekday"] = "flat"
    hour: Annotated[int, Field(ge=0, le=23)] = 12
    composition: ClassShares = ClassShares()
    slow_lane_departure: SlowLaneProbability = SlowLaneProbability()
    dt_s: Annotated[float, Field(gt=0.0, le=1.0)] = P.DT_TRAFFIC_S
    lane_change_duration_s: Annotated[float, Field(ge=0.0, le=10.0)] = P.LANE_CHANGE_DURATION_S
    warmup_s: Annotated[float, Field(ge=0.0, le=7200.0)] = P.TRAFFIC_WARMUP_S
    entry_margin_m: Annotated[float, Field(ge=0.0, le=P.MAX_ENTRY_MARGIN_M)] = P.ENTRY_MARGIN_M
    security: Annotated[float, Field(ge=0.0, le=1.0)] = P.WIEDEMANN["security"]
    estimation: Annotated[float, Field(ge=0.0, le=1.0)] = P.WIEDEMANN["estimation"]
    #: incidents during the run (``[[traffic.incidents]]`` tables); none by default
    incidents: tuple[IncidentConfig, ...] = ()
    #: lane closures during the run (``[[traffic.lane_closures]]`` tables); none by default
    lane_closures: tuple[LaneClosureConfig, ...] = ()
    #: flow per direction [eastbound, westbound] [veh/h], instead of daily_volume x profile
    #: x direction share (e.g. parameters.PEAK_HOUR_FLOW_VEH_H); none by default
    hourly_flow_veh_h: (
        tuple[Annotated[float, Field(ge=0.0, le=10_000.0)], Annotated[float, Field(ge=0.0, le=10_000.0)]] | None
    ) = None

    @model_validator(mode="after")
    def _lane_change_spans_steps(self):
        if 0.0 < self.lane_change_duration_s < self.dt_s:
            raise ValueError(
                f"lane_change_duration_s ({self.lane_change_duration_s} s) is shorter than one "
                f"traffic step dt_s ({self.dt_s} s): lateral positions would jump a lane width"
            )
        return self

    def hourly_volume(self) -> float:
        """Two-way flow in the simulated hour [veh/h]."""
        if self.hourly_flow_veh_h is not None:
            return float(sum(self.hourly_flow_veh_h))
        return self.daily_volume * P.HOURLY_PROFILES[self.profile][self.hour]

    def arrival_rates(self) -> tuple[float, float]:
        """Arrival rate of each direction (eastbound, westbound) in the simulated hour [veh/s]."""
        if self.hourly_flow_veh_h is not None:
            return tuple(float(f) / 3600.0 for f in self.hourly_flow_veh_h)
        flow_vps = self.hourly_volume() / 3600.0
        return (flow_vps * self.eastbound_share, flow_vps * (1.0 - self.eastbound_share))


class SpeedRule(_Section):
    """One row of the wind rule: for lower <= U < upper the limit is limit_kmh."""

    lower_ms: Annotated[float, Field(ge=0.0)]
    upper_ms: Annotated[float, Field(gt=0.0)]
    limit_kmh: Annotated[float, Field(gt=0.0, le=200.0)]


def _default_rules() -> tuple[SpeedRule, ...]:
    return tuple(SpeedRule(lower_ms=lo, upper_ms=hi, limit_kmh=v) for lo, hi, v in P.WIND_SPEED_RULES)


class WindConfig(_Section):
    """Mean wind and the traffic rule it implies.

    Give either ``mean_speed_ms`` (fixed) or ``speed_range_ms`` (the mean wind of each
    realisation is drawn uniformly from it with the realisation's seed), not both: given
    together they are refused (the fixed mean would win and the range be ignored). With
    ``mean_speed_ms`` given, the default range is dropped from the validated section
    (``speed_range_ms`` None), so that the resolved scenario shows the one wind that runs
    and validates again as it is.
    """

    enabled: bool = True
    mean_speed_ms: Annotated[float, Field(ge=0.0, le=100.0)] | None = None
    speed_range_ms: tuple[float, float] | None = (20.0, 25.0)
    closure_speed_ms: Annotated[float, Field(gt=0.0)] = P.CLOSURE_WIND_SPEED_MS
    speed_rules: tuple[SpeedRule, ...] = Field(default_factory=_default_rules)

    @model_validator(mode="after")
    def _consistent(self):
        if self.mean_speed_ms is not None and self.speed_range_ms is not None:
            if "speed_range_ms" in self.model_fields_set:
                raise ValueError(
                    f"wind.mean_speed_ms = {self.mean_speed_ms} and wind.speed_range_ms = "
                    f"{list(self.speed_range_ms)} are given together; give one: mean_speed_ms (a fixed mean "
                    "wind) or speed_range_ms (each realisation's mean drawn from the range)"
                )
            object.__setattr__(self, "speed_range_ms", None)  # the default range, not used
        if self.speed_range_ms is not None:
            lo, hi = self.speed_range_ms
            if not (0.0 <= lo <= hi):
                raise ValueError(
                    f"speed_range_ms must be [low, high] with 0 <= low <= high, got {list(self.speed_range_ms)}"
                )
        rules = sorted(self.speed_rules, key=lambda r: r.lower_ms)
        for a, b in zip(rules, rules[1:]):
            if abs(a.upper_ms - b.lower_ms) > 1e-9:
                raise ValueError(f"speed_rules leave a gap or overlap between {a.upper_ms} and {b.lower_ms} m/s")
        for r in rules:
            if r.upper_ms <= r.lower_ms:
                raise ValueError(f"speed rule with upper_ms {r.upper_ms} <= lower_ms {r.lower_ms}")
        return self

    def resolve_mean_speed(self, rng: np.random.Generator | None = None) -> float:
        """The mean wind speed of one realisation [m/s]."""
        if self.mean_speed_ms is not None:
            return float(self.mean_speed_ms)
        if self.speed_range_ms is None:
            raise ScenarioError("wind: give mean_speed_ms or speed_range_ms")
        lo, hi = self.speed_range_ms
        if rng is None:
            return 0.5 * (lo + hi)
        return float(rng.uniform(lo, hi))

    def check_open(self, mean_speed_ms: float) -> None:
        """Raise :class:`BridgeClosedError` for a mean wind above closure."""
        if mean_speed_ms > self.closure_speed_ms:
            mean, closure = _apart(mean_speed_ms, self.closure_speed_ms)
            raise BridgeClosedError(
                f"bridge closed: mean wind {mean} m/s is above the closure speed "
                f"{closure} m/s; no traffic is allowed on the deck "
                "(lower wind.mean_speed_ms / wind.speed_range_ms, or run scenario W only: --scenario W)"
            )

    def speed_limit_kmh(self, mean_speed_ms: float) -> float:
        """Deck speed limit for a mean wind speed, from the rule table [km/h]."""
        self.check_open(mean_speed_ms)
        for rule in self.speed_rules:
            if rule.lower_ms <= mean_speed_ms < rule.upper_ms or (
                mean_speed_ms == rule.upper_ms == self.closure_speed_ms
            ):
                return rule.limit_kmh
        raise ScenarioError(f"wind.speed_rules has no row for a mean wind of {mean_speed_ms} m/s")


def _apart(value: float, limit: float) -> tuple[str, str]:
    """``value`` and ``limit`` with the same number of decimals, at least 2 and as many as
    it takes for them to read differently: at 2 decimals alone a mean wind of 25.0001 m/s
    reads "25.00", the closure speed it is refused against.

    Returns
    -------
    tuple of str
        The two numbers, formatted alike.
    """
    for decimals in range(2, 17):
        a, b = f"{value:.{decimals}f}", f"{limit:.{decimals}f}"
        if a != b:
            return a, b
    return repr(float(value)), repr(float(limit))


PositiveFloat = Annotated[float, Field(gt=0.0)]


class TurbulenceConfig(_Section):
    """Turbulence along the deck (defaults graded in bridgesim.parameters; bridgesim.bridge.turbulence)."""

    intensity_u: Annotated[float, Field(ge=0.0, le=0.5)] = P.TURBULENCE_INTENSITY_U
    intensity_ratio_v: Annotated[float, Field(ge=0.0, le=2.0)] = P.INTENSITY_RATIO_V
    intensity_ratio_w: Annotated[float, Field(ge=0.0, le=2.0)] = P.INTENSITY_RATIO_W
    length_scale_u: PositiveFloat = P.LENGTH_SCALE_U_M
    length_scale_v: PositiveFloat = P.LENGTH_SCALE_V_M
    length_scale_w: PositiveFloat = P.LENGTH_SCALE_W_M
    decay_u: Annotated[float, Field(ge=0.0)] = P.DAVENPORT_DECAY["u"]
    decay_v: Annotated[float, Field(ge=0.0)] = P.DAVENPORT_DECAY["v"]
    decay_w: Annotated[float, Field(ge=0.0)] = P.DAVENPORT_DECAY["w"]
    n_points: Annotated[int, Field(ge=2, le=5000)] = P.N_WIND_POINTS
    dt_s: Annotated[float, Field(gt=0.0, le=1.0)] = P.DT_WIND_S
    method: Literal["ar1", "cholesky"] = "ar1"
    segment_s: Annotated[float, Field(ge=0.0, le=7200.0)] = P.TURBULENCE_SEGMENT_S
    segment_overlap_s: Annotated[float, Field(gt=0.0, le=3600.0)] = P.TURBULENCE_SEGMENT_OVERLAP_S

    @model_validator(mode="after")
    def _segments_fit(self):
        if self.segment_s == 0:
            return self
        for name, value in (("segment_s", self.segment_s), ("segment_overlap_s", self.segment_overlap_s)):
            ratio = value / self.dt_s
            if abs(ratio - round(ratio)) > 1e-6:
                raise ValueError(
                    f"turbulence.{name} = {value:g} s must be a whole number of wind steps (turbulence.dt_s = "
                    f"{self.dt_s:g} s)"
                )
        if self.overlap_samples >= self.segment_samples:
            raise ValueError(
                f"turbulence.segment_overlap_s = {self.segment_overlap_s:g} s must be shorter than "
                f"turbulence.segment_s = {self.segment_s:g} s (allowed 0 < segment_overlap_s < segment_s)"
            )
        return self

    @property
    def segment_samples(self) -> int:
        """Segment length B in wind steps [-] (0: the record is generated whole)."""
        return int(round(self.segment_s / self.dt_s))

    @property
    def overlap_samples(self) -> int:
        """Fade length O in wind steps [-]."""
        return int(round(self.segment_overlap_s / self.dt_s))

    def parameters(self):
        from .bridge.turbulence import TurbulenceParameters

        return TurbulenceParameters(**{k: getattr(self, k) for k in TurbulenceParameters.__dataclass_fields__})


class AeroConfig(_Section):
    """Deck aerodynamics (bridgesim.bridge.aero): the IABSE TG3.1 benchmark coefficients by
    default (bridgesim.parameters)."""

    air_density: Annotated[float, Field(gt=0.5, lt=2.0)] = P.AIR_DENSITY
    width_m: PositiveFloat = P.DECK_WIDTH_M
    reference_offsets: tuple[float, float, float] = P.REFERENCE_POINT_OFFSETS
    static_angle_deg: Annotated[float, Field(ge=-10.0, le=10.0)] = 0.0
    coefficients_file: str | None = None
    drag_reference_m: PositiveFloat | None = None
    lift_reference_m: PositiveFloat | None = None
    moment_reference_m: PositiveFloat | None = None
    #: increments of (C_D, C_L, C_M, dC_D, dC_L, dC_M) per unit occupancy of the windward
    #: (y < 0) and leeward side, and the vehicle height of a unit occupancy [m]
    #: (mechanisms.traffic_deck_aerodynamics; bridgesim.traffic.traffic_aero)
    traffic_increments_windward: tuple[float, float, float, float, float, float] = P.TRAFFIC_DECK_AERO["windward"]
    traffic_increments_leeward: tuple[float, float, float, float, float, float] = P.TRAFFIC_DECK_AERO["leeward"]
    traffic_reference_height_m: Annotated[float, Field(gt=0.0, le=10.0)] = P.TRAFFIC_DECK_AERO["reference_height_m"]
    #: the deck's aerodynamic model in the time domain: "quasi-steady", or "unsteady"
    #: (self-excited forces from flutter derivatives with lag states, buffeting through the
    #: admittance; bridgesim.bridge.unsteady, parameters.DECK_AERO_MODEL)
    model: Literal["quasi-steady", "unsteady"] = P.DECK_AERO_MODEL
    #: the unsteady model's flutter derivatives: "flat-plate" (Theodorsen), "scaled-flat-plate"
    #: (the plate scaled to the deck's static slopes), "quasi-steady" (the quasi-steady
    #: forces written as derivatives) or a CSV file (bridgesim.bridge.flutter_derivatives.read_csv)
    flutter_derivatives: str = P.UNSTEADY_FLUTTER_DERIVATIVES
    #: the unsteady model's admittance of the lift and moment: "none" or "liepmann"
    admittance: Literal["none", "liepmann"] = "none"
    #: lags of the derivatives' rational approximation; states of the admittance filter
    #: (4 or 5: the fits of fewer or more miss Liepmann's by over 5 %, parameters.UNSTEADY_ADMITTANCE_STATES)
    rational_lags: Annotated[int, Field(ge=1, le=6)] = P.UNSTEADY_RATIONAL_LAGS
    admittance_states: Annotated[int, Field(ge=4, le=5)] = P.UNSTEADY_ADMITTANCE_STATES

    @field_validator("flutter_derivatives")
    @classmethod
    def _known_derivatives(cls, choice):
        from .bridge.flutter_derivatives import BUILT_IN_SETS, DerivativesError, read_csv

        if choice not in BUILT_IN_SETS:
            try:
                read_csv(choice)
            except DerivativesError as err:
                raise ValueError(f"{choice!r} is not one of {list(BUILT_IN_SETS)} nor a readable set: {err}") from None
        return choice


class RoadConfig(_Section):
    """Road surface (ISO 8608 classes; bridgesim.vehicles.roughness)."""

    enabled: bool = True
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = P.ROAD_CLASS
    #: G_d(n0) [m^3] at n0 = parameters.ROAD_N0 instead of the class's geometric mean
    #: (parameters.ROAD_CLASS_LEVELS), e.g. a class's boundary (parameters.SAFETY_BANDS)
    roughness_level_m3: Annotated[float, Field(gt=0.0, le=0.1)] | None = None
    band_cycles_per_m: tuple[PositiveFloat, PositiveFloat] = P.ROAD_BAND
    dx_m: Annotated[float, Field(gt=0.0, le=0.5)] = P.ROAD_DX_M
    contact_length_m: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0

    @model_validator(mode="after")
    def _band(self):
        lo, hi = self.band_cycles_per_m
        if lo >= hi:
            raise ValueError(f"band_cycles_per_m must be [low, high] with low < high, got {[lo, hi]}")
        if hi >= 0.5 / self.dx_m:
            raise ValueError(f"dx_m {self.dx_m} m cannot resolve {hi} cycles/m (Nyquist {0.5 / self.dx_m:g})")
        return self


VehicleClass = Literal[P.VEHICLE_CLASSES]  # the class names, in parameters.VEHICLE_CLASSES

#: Keys of an override that the dynamic model reads (bridgesim.vehicles.models.build): top level,
#: per body and per axle. ``length`` is also SUMO's vType length.
MODEL_KEYS = (
    "length",
    "bodies",
    "axles",
    "kingpin",
    "front_share",
    "tractor_cg",
    "trailer_cg",
    "tridem_target_kg",
    "fifth_wheel_roll_stiffness",
    "fifth_wheel_height",
    "unit_tip_lift",
)
BODY_KEYS = ("mass", "I_pitch", "I_roll", "cg")
AXLE_KEYS = ("x", "k_s", "c_s", "m_u", "k_t", "c_t", "track", "body", "group")
#: Keys of an override that go to SUMO's vType only (parameters.VEHICLE_TYPES).
SUMO_TYPE_KEYS = ("max_speed_kmh", "accel", "decel", "emergency_decel", "speed_factor")


class _SumoType(_Section):
    """The SUMO-only values a vehicle override may change (checked ranges)."""

    max_speed_kmh: Annotated[float, Field(gt=0.0, le=250.0)] | None = None
    accel: Annotated[float, Field(gt=0.0, le=10.0)] | None = None
    decel: Annotated[float, Field(gt=0.0, le=15.0)] | None = None
    emergency_decel: Annotated[float, Field(gt=0.0, le=20.0)] | None = None
    speed_factor: tuple[float, float, float, float] | None = None


def _check_number(key: str, value, whole: bool = False) -> None:
    """Refuse a value of a vehicle override that is not a TOML number (the overrides are
    free tables, so the sections' strict types do not reach them).

    Parameters
    ----------
    key : str
        How the value is named in the message.
    value : object
        The value given.
    whole : bool
        An index (a whole number) rather than a quantity.
    """
    kinds = (int,) if whole else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds):
        expected = "a whole number" if whole else "a number"
        raise ValueError(f"{key} = {value!r}: expected {expected}, got {_kind(value)}")


def _kind(value, unquoted: str = "a number") -> str:
    """What a scenario value is, in TOML's words (for messages about a wrong type).

    Parameters
    ----------
    value : object
        The value given.
    unquoted : str
        What a string stands in for (the hint to write it without quotes).
    """
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return f"a string; write {unquoted} without quotes"
    if isinstance(value, (list, tuple)):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, int):
        return "an integer"
    return f"a {type(value).__name__}"


def _check_override_keys(name: str, extra: dict) -> None:
    """Refuse keys of ``[vehicles.overrides.<name>]`` that neither the model nor SUMO reads."""
    where = f"[vehicles.overrides.{name}]"
    allowed = MODEL_KEYS + SUMO_TYPE_KEYS
    for key in extra:
        if key not in allowed:
            raise ValueError(f"{where}: unknown key {key!r}; allowed: {', '.join(allowed)}")
    for key in MODEL_KEYS:
        if key in extra and key not in ("bodies", "axles"):
            _check_number(f"{where}: {key}", extra[key])
    for part, keys in (("bodies", BODY_KEYS), ("axles", AXLE_KEYS)):
        items = extra.get(part, [])
        if not isinstance(items, (list, tuple)) or not all(isinstance(i, dict) for i in items):
            raise ValueError(f"{where}: {part} must be a list of tables, got {items!r}")
        for i, item in enumerate(items):
            for key in item:
                if key not in keys:
                    raise ValueError(f"{where}: {part}[{i}] has unknown key {key!r}; allowed: {', '.join(keys)}")
                if key != "group":  # the axle group is a name ("steer", "tridem"); the rest are numbers
                    _check_number(f"{where}: {part}[{i}].{key}", item[key], whole=key == "body")
    sumo = {k: extra[k] for k in SUMO_TYPE_KEYS if k in extra}
    try:
        checked = _SumoType.model_validate(sumo)
    except ValidationError as err:
        e = err.errors()[0]
        raise ValueError(f"{where}: {e['loc'][0]} {e['msg']} (got {e.get('input')!r})") from None
    if checked.speed_factor is not None:
        mean, sd, lo, hi = checked.speed_factor
        if not (sd >= 0 and 0 < lo <= mean <= hi <= 3):
            raise ValueError(
                f"{where}: speed_factor must be [mean, sd, min, max] with sd >= 0 and "
                f"0 < min <= mean <= max <= 3, got {list(checked.speed_factor)}"
            )
    decel = checked.decel or P.VEHICLE_TYPES[name]["decel"]
    emergency = checked.emergency_decel or P.VEHICLE_TYPES[name]["emergency_decel"]
    if emergency < decel:
        raise ValueError(f"{where}: emergency_decel {emergency} m/s^2 is below decel {decel} m/s^2")


class VehiclesConfig(_Section):
    """Vehicle models (graded parameter sets in bridgesim.parameters; bridgesim.vehicles.models).

    ``overrides`` replaces parts of a class's reference parameter set, e.g.
    ``[vehicles.overrides.car] length = 4.8``; the merged set is checked by building it.
    The keys are those of ``parameters.VEHICLE_MODELS`` (:data:`MODEL_KEYS`) and the SUMO
    type values of ``parameters.VEHICLE_TYPES`` (:data:`SUMO_TYPE_KEYS`: ``max_speed_kmh``,
    ``accel``, ``decel``, ``emergency_decel``, ``speed_factor``); ``length`` sets both the
    dynamic model's and SUMO's length. Any other key is refused.
    """

    unsprung_mass_rel_sd: Annotated[float, Field(ge=0.0, le=0.2)] = P.UNSPRUNG_MASS_REL_SD
    #: measured aerodynamic coefficient curves (CSV: class, yaw_deg, C_S, C_L, C_R, C_P);
    #: classes it does not hold keep the assumed curves of parameters.VEHICLE_AERO
    aero_coefficients_file: str | None = None
    #: the assumed coefficient curves' form over the yaw angle: "sine" or "plateau"
    #: (parameters.VEHICLE_AERO_YAW_CURVE), and the plateau's yaw angle [deg]
    aero_yaw_curve: Literal["sine", "plateau"] = P.VEHICLE_AERO_YAW_CURVE
    aero_plateau_yaw_deg: Annotated[float, Field(ge=10.0, le=80.0)] = P.VEHICLE_AERO_PLATEAU_YAW_DEG
    #: factors on the side force, lift and rolling moment coefficients, assumed or measured [-]
    #: (uncertainty bands: parameters.ASSUMPTION_BANDS; 1 the tables as they are)
    aero_side_force_scale: Annotated[float, Field(ge=0.0, le=3.0)] = 1.0
    aero_lift_scale: Annotated[float, Field(ge=0.0, le=3.0)] = 1.0
    aero_rolling_moment_scale: Annotated[float, Field(ge=0.0, le=3.0)] = 1.0
    #: factors on the vehicles' aerodynamic loads in the windward and leeward lanes [-]
    #: (parameters.VEHICLE_AERO_LANE_FACTORS)
    aero_lane_factor_windward: Annotated[float, Field(ge=0.0, le=2.0)] = P.VEHICLE_AERO_LANE_FACTORS["windward"]
    aero_lane_factor_leeward: Annotated[float, Field(ge=0.0, le=2.0)] = P.VEHICLE_AERO_LANE_FACTORS["leeward"]
    #: road surface for the side-slip index: friction of parameters.FRICTION_COEFFICIENTS
    road_surface: Literal["dry", "wet"] = "dry"
    suspension_rel_sd: Annotated[float, Field(ge=0.0, le=0.2)] = 0.0
    overrides: dict[VehicleClass, dict] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _buildable(self):
        from .vehicles.models import VehicleError, build
        from .vehicles.vehicle_aero import VehicleAeroError, read_coefficients

        if self.aero_coefficients_file:
            try:
                read_coefficients(self.aero_coefficients_file)
            except VehicleAeroError as err:
                raise ValueError(f"aero_coefficients_file: {err}") from None

        for name, extra in self.overrides.items():
            _check_override_keys(name, extra)
            try:
                build(name, self.parameters(name))
            except VehicleError as err:
                raise ValueError(str(err)) from None
            except (KeyError, TypeError) as err:
                raise ValueError(f"vehicle {name!r}: malformed override ({err})") from None
        return self

    def parameters(self, name: str) -> dict:
        """The dynamic model's parameter set of class ``name``, overrides merged (SUMO-only keys left out)."""
        extra = {k: v for k, v in self.overrides.get(name, {}).items() if k not in SUMO_TYPE_KEYS}
        return merge(P.VEHICLE_MODELS[name], extra)

    def sumo_types(self) -> dict:
        """SUMO type data of every class: ``parameters.VEHICLE_TYPES`` with the overrides.

        Returns
        -------
        dict
            Class name -> dict with ``length`` [m], ``max_speed_kmh`` [km/h], ``accel``,
            ``decel``, ``emergency_decel`` [m/s^2], ``vclass`` and ``speed_factor``
            (mean, sd, min, max) [-], in ``parameters.VEHICLE_CLASSES`` order.
        """
        out = {}
        for name in P.VEHICLE_CLASSES:
            extra = self.overrides.get(name, {})
            out[name] = {**P.VEHICLE_TYPES[name], **{k: extra[k] for k in ("length", *SUMO_TYPE_KEYS) if k in extra}}
        return out

    def class_lengths(self) -> np.ndarray:
        """Vehicle length of each class in ``parameters.VEHICLE_CLASSES`` order [m] (SUMO and model alike)."""
        types = self.sumo_types()
        return np.array([float(types[c]["length"]) for c in P.VEHICLE_CLASSES])


#: Physical mechanisms that can be switched off, each on its own: one field per row of
#: bridgesim.mechanisms.MECHANISMS (their defaults, graded in bridgesim.parameters), and
#: the factor on the traffic's deck increments (a sensitivity study: 0 is the bare deck, 2
#: doubles them). With a mechanism off the results are those of the revision before it
#: existed, bit for bit (tests/test_reference.py). The older keys of two of them
#: (``solver.vehicle_model``, ``aero.linearised``) are read as the mechanism when a scenario
#: is validated (:meth:`Scenario._older_mechanism_keys`) and are not kept.
MechanismsConfig = create_model(
    "MechanismsConfig",
    __base__=_Section,
    __module__=__name__,
    **mechanisms.config_fields(),
    traffic_deck_aero_scale=(Annotated[float, Field(ge=0.0, le=10.0)], 1.0),
)


class BridgeConfig(_Section):
    """The structure: the default Great Belt model or a modal file from an FE program."""

    modal_file: str | None = None
    renormalise: bool = False
    n_modes: Annotated[int, Field(ge=1, le=200)] = P.N_MODES
    #: damping ratio of every mode [-], over the model's own; None (the default): the
    #: model's own damping, parameters.STRUCTURAL_DAMPING for the built-in model and each
    #: mode's ``zeta`` for a modal file. The resolved scenario (the ``runs`` table's
    #: ``scenario_json``) so tells which applied: None the model's, a number the scenario's.
    damping_ratio: Annotated[float, Field(ge=0.0, lt=1.0)] | None = None
    #: road surface above the deck's reference point [m]: the lever of the vehicles' side forces
    road_above_shear_centre_m: Annotated[float, Field(ge=-10.0, le=10.0)] = P.ROAD_ABOVE_SHEAR_CENTRE_M
    #: the default bridge's structural model (not a modal file's): "cable_dofs" (the cables'
    #: own motion and the deck's longitudinal motion, bridgesim.bridge.suspension) or
    #: "deflection_theory" (the earlier model: cables tied to the deck, the deck held at
    #: the pylons)
    structure: Literal["cable_dofs", "deflection_theory"] = P.BRIDGE_STRUCTURE
    #: vertical (and so torsional) bearings of the deck at the pylons (cable_dofs only)
    pylon_vertical_bearing: bool = P.PYLON_VERTICAL_BEARING
    #: longitudinal stiffness of a pylon top against the cable saddles [N/m] (cable_dofs only;
    #: parameters.PYLON_LONGITUDINAL_STIFFNESS_N_PER_M)
    pylon_longitudinal_stiffness_n_per_m: Annotated[float, Field(gt=0.0, le=1e12)] = (
        P.PYLON_LONGITUDINAL_STIFFNESS_N_PER_M
    )
    #: the deck's longitudinal buffers at the anchor blocks under dynamic loads (cable_dofs only)
    longitudinal_buffers: Literal["locked", "free"] = P.LONGITUDINAL_BUFFERS


class SolverConfig(_Section):
    """Coupled integration (bridgesim.solver.coupling)."""

    dt_s: Annotated[float, Field(gt=0.0, le=0.1)] = P.DT_STRUCTURE_S
    tolerance: Annotated[float, Field(gt=0.0, le=1e-3)] = P.COUPLING_TOLERANCE
    max_iterations: Annotated[int, Field(ge=1, le=1000)] = P.COUPLING_MAX_ITERATIONS
    min_steps_per_period: Annotated[float, Field(ge=2.0, le=100.0)] = P.MIN_STEPS_PER_PERIOD
    run_up_s: Annotated[float, Field(ge=0.0, le=3600.0)] = P.RUN_UP_S
    #: how the bridge starts: "static" (at rest in its static equilibrium under the mean
    #: wind and the first vehicles), or "stationary" (plus a modal state drawn from the
    #: stationary buffeting response at the realisation's mean wind; bridgesim.bridge.buffeting)
    start: Literal["static", "stationary"] = P.BRIDGE_START
    #: initial size of the vehicle pool; it doubles when full (the deck window holds ~100-200)
    vehicle_capacity: Annotated[int, Field(ge=1, le=100_000)] = 256
    #: SUMO in a thread of its own, one step ahead of the solver (same results): "auto" uses
    #: it when there are two cores per concurrent run (bridgesim.studies.study.traffic_thread_wanted)
    traffic_thread: Literal["auto", "on", "off"] = "auto"
    #: how the deck's aerodynamic forces are stepped: "substep" (the non-linear forces at
    #: every substep and pass) or "multirate" (the still deck's forces at the wind's samples
    #: and the motion's part linearised at every pass; bridgesim.parameters.DECK_AERO_STEP)
    deck_aero_step: Literal[P.DECK_AERO_STEPS] = P.DECK_AERO_STEP
    #: how a step couples the deck and the vehicles: "iterated" (fixed-point passes until
    #: ``tolerance``) or "staggered" (one pass a substep, the tolerance met only by the
    #: first substep of every traffic step, which iterates and measures the contraction;
    #: bridgesim.parameters.COUPLING_SCHEME, docs/staggered.md)
    coupling: Literal[P.COUPLING_SCHEMES] = P.COUPLING_SCHEME
    #: the staggered coupling stops a run whose fixed point's contraction (the second pass's
    #: change over the first's, on the first substep of every traffic step) exceeds this
    #: (bridgesim.parameters.STAGGERED_MAX_CONTRACTION)
    staggered_max_contraction: Annotated[float, Field(gt=0.0, lt=1.0)] = P.STAGGERED_MAX_CONTRACTION

    @model_validator(mode="after")
    def _staggered_needs_two_passes(self):
        if self.coupling == "staggered" and self.max_iterations < 2:
            raise ValueError(
                f'solver.max_iterations = {self.max_iterations}: with solver.coupling = "staggered" it must be '
                "at least 2 (the first substep of every traffic step iterates and measures the contraction)"
            )
        return self


class OutputConfig(_Section):
    """What is written and how often (bridgesim.results.tables)."""

    dt_s: Annotated[float, Field(gt=0.0, le=10.0)] = P.OUTPUT_DT_S
    vehicle_dt_s: Annotated[float, Field(gt=0.0, le=60.0)] = P.VEHICLE_OUTPUT_DT_S
    station_spacing_m: PositiveFloat = P.OUTPUT_STATION_SPACING_M
    envelope_spacing_m: PositiveFloat = P.ENVELOPE_SPACING_M
    vehicles: bool = True


class SNCurveConfig(_Section):
    """An S-N curve (bridgesim.bridge.fatigue.SNCurve): category at 2e6 cycles [MPa], slopes,
    knee and cut-off [cycles], partial factor on the strength."""

    category_mpa: Annotated[float, Field(gt=0.0, le=2000.0)]
    m1: Annotated[float, Field(ge=1.0, le=20.0)] = 3.0
    m2: Annotated[float, Field(ge=1.0, le=30.0)] = 5.0
    knee_cycles: Annotated[float, Field(ge=2e6, le=1e12)] = 5e6
    cutoff_cycles: Annotated[float, Field(ge=2e6, le=1e15)] = 1e8
    gamma_mf: Annotated[float, Field(ge=1.0, le=3.0)] = 1.0
    source: str = ""

    @model_validator(mode="after")
    def _ordered(self):
        if self.cutoff_cycles < self.knee_cycles:
            raise ValueError(
                f"cutoff_cycles = {self.cutoff_cycles:g} is below knee_cycles = {self.knee_cycles:g}; "
                "allowed: cutoff_cycles >= knee_cycles"
            )
        return self


class FatigueDetailConfig(_Section):
    """A structural detail (bridgesim.bridge.details.Detail): what it is, where, and its curve."""

    kind: Literal["hanger", "cable", "deck_normal", "deck_shear"]
    x_m: Annotated[float, Field(ge=0.0, le=P.DECK_LENGTH_M)]
    sn_curve: str
    side: Literal["windward", "leeward"] = "windward"
    y_m: Annotated[float, Field(ge=-P.DECK_WIDTH_M, le=P.DECK_WIDTH_M)] = 0.0
    z_m: Annotated[float, Field(ge=-10.0, le=10.0)] = 0.0
    area_m2: Annotated[float, Field(ge=0.0, le=10.0)] = 0.0
    enclosed_area_m2: Annotated[float, Field(ge=0.0, le=1000.0)] = 0.0
    wall_m: Annotated[float, Field(ge=0.0, le=0.2)] = 0.0
    modulus_pa: Annotated[float, Field(ge=0.0, le=1e12)] = 0.0

    @model_validator(mode="after")
    def _what_the_kind_needs(self):
        needs = {
            "hanger": ("area_m2",),
            "cable": ("area_m2",),
            "deck_normal": ("modulus_pa",),
            "deck_shear": ("enclosed_area_m2", "wall_m"),
        }[self.kind]
        for key in needs:
            if getattr(self, key) <= 0.0:
                raise ValueError(f"{key} = {getattr(self, key):g}: a {self.kind} detail needs it positive")
        if self.kind == "deck_normal" and self.y_m == 0.0 and self.z_m == 0.0:
            raise ValueError("y_m = z_m = 0: the centroid has no bending stress; give the fibre's y_m or z_m")
        return self


def _default_details() -> dict:
    return {name: FatigueDetailConfig(**d) for name, d in P.FATIGUE_DETAILS.items()}


class FatigueConfig(_Section):
    """Fatigue of named details (bridgesim.analysis.fatigue): read by ``bridgesim fatigue``
    after the runs, so it is not part of a run's fingerprint.

    ``details`` given replaces the default set (each detail complete); ``sn_curves`` given
    adds to the default curves or replaces one of the same name.
    """

    details: dict[str, FatigueDetailConfig] = Field(default_factory=_default_details)
    sn_curves: dict[str, SNCurveConfig] = {}
    weibull_scale_ms: Annotated[float, Field(gt=0.0, le=50.0)] = P.WIND_WEIBULL_SCALE_MS
    weibull_shape: Annotated[float, Field(ge=0.5, le=10.0)] = P.WIND_WEIBULL_SHAPE
    crosswind_share: Annotated[float, Field(ge=0.0, le=1.0)] = P.CROSSWIND_SHARE
    design_life_years: Annotated[float, Field(gt=0.0, le=1000.0)] = P.DESIGN_LIFE_YEARS

    def curves(self) -> dict:
        """Every S-N curve by name: the defaults with this section's over them (MPa as given)."""
        out = {name: SNCurveConfig(**c) for name, c in P.SN_CURVES.items()}
        out.update(self.sn_curves)
        return out

    @model_validator(mode="after")
    def _curves_named(self):
        if not self.details:
            raise ValueError("details = {}: give at least one detail")
        known = self.curves()
        for name, d in self.details.items():
            if d.sn_curve not in known:
                raise ValueError(
                    f"details.{name}.sn_curve = {d.sn_curve!r}: no such curve; allowed: {sorted(known)} "
                    "(or add it under fatigue.sn_curves)"
                )
        return self


class ClassBan(_Section):
    """A vehicle class kept off the bridge while the anemometer's mean wind is at or above
    ``above_ms`` (bridgesim.traffic.operation)."""

    vclass: VehicleClass
    above_ms: Annotated[float, Field(gt=0.0, le=100.0)]


class OperationConfig(_Section):
    """The bridge operator's response to the wind during a run (bridgesim.traffic.operation).

    Off (the default): the speed limit is fixed for the run from the realisation's mean
    wind. On: an anemometer at ``anemometer_x_m`` reads the simulated wind; its moving mean
    sets the limit through ``wind.speed_rules``, closes the bridge at
    ``wind.closure_speed_ms`` and applies ``bans``; every change is logged with its time and
    reading in the ``traffic_events`` table.
    """

    wind_responsive: bool = P.WIND_RESPONSIVE_OPERATION
    anemometer_x_m: Annotated[float, Field(ge=0.0, le=P.DECK_LENGTH_M)] = P.ANEMOMETER_X_M
    mean_window_s: Annotated[float, Field(gt=0.0, le=3600.0)] = P.ANEMOMETER_MEAN_WINDOW_S
    gust_window_s: Annotated[float, Field(gt=0.0, le=60.0)] = P.ANEMOMETER_GUST_WINDOW_S
    #: a relaxation waits until the last change is this old [s]; tightening acts at once
    hold_s: Annotated[float, Field(ge=0.0, le=3600.0)] = P.OPERATION_HOLD_S
    bans: tuple[ClassBan, ...] = ()


ScenarioName = Literal["W", "T", "WT"]


class Scenario(_Section):
    """A complete, validated scenario."""

    name: str = "scenario"
    case: Annotated[int, Field(ge=0, le=99)] = 0
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    duration_s: Annotated[float, Field(gt=0.0, le=86_400.0)] = P.RECORDED_DURATION_S
    traffic: TrafficConfig = TrafficConfig()
    wind: WindConfig = WindConfig()
    turbulence: TurbulenceConfig = TurbulenceConfig()
    aero: AeroConfig = AeroConfig()
    road: RoadConfig = RoadConfig()
    vehicles: VehiclesConfig = VehiclesConfig()
    mechanisms: MechanismsConfig = MechanismsConfig()
    operation: OperationConfig = OperationConfig()
    bridge: BridgeConfig = BridgeConfig()
    solver: SolverConfig = SolverConfig()
    output: OutputConfig = OutputConfig()
    fatigue: FatigueConfig = FatigueConfig()
    scenarios: tuple[ScenarioName, ...] = ("W", "T", "WT")
    realisations: Annotated[int, Field(ge=1, le=10_000)] = P.REALISATIONS_PER_CASE

    @field_validator("scenarios")
    @classmethod
    def _some_scenario(cls, names):
        if not names:  # a study of nothing would write nothing and exit 0
            raise ValueError('[] runs nothing; allowed: a non-empty list of W, T, WT, e.g. ["W", "T", "WT"]')
        return names

    @model_validator(mode="before")
    @classmethod
    def _older_mechanism_keys(cls, data):
        """Read ``solver.vehicle_model`` and ``aero.linearised``, the older keys of two
        mechanisms (bridgesim.mechanisms.OLDER_KEYS), as the mechanism, and drop them: the
        mechanism is the one switch. Given with the mechanism's own key, they must agree."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        for section, key, name, on_for in mechanisms.OLDER_KEYS:
            table = data.get(section)
            if not isinstance(table, dict) or key not in table:
                continue
            table = dict(table)
            old = table.pop(key)
            data[section] = table
            if isinstance(old, bool) is not isinstance(next(iter(on_for)), bool) or old not in on_for:
                allowed = " or ".join(repr(v) for v in on_for)
                raise ValueError(f"{section}.{key} = {old!r}: allowed {allowed} (the older key of mechanisms.{name})")
            switches = dict(data.get("mechanisms") or {})
            if name in switches and switches[name] != on_for[old]:
                agreeing = next(v for v, on in on_for.items() if on == switches[name])
                raise ValueError(
                    f"mechanisms.{name} = {str(switches[name]).lower()} and {section}.{key} = {old!r} disagree "
                    f"(they are the same switch: give one, or {section}.{key} = {agreeing!r})"
                )
            switches[name] = on_for[old]
            data["mechanisms"] = switches
        return data

    @model_validator(mode="after")
    def _steps_fit(self):
        for name, value in (
            ("duration_s", self.duration_s),
            ("solver.run_up_s", self.solver.run_up_s),
            ("output.dt_s", self.output.dt_s),
            ("output.vehicle_dt_s", self.output.vehicle_dt_s),
        ):
            ratio = value / self.traffic.dt_s
            if abs(ratio - round(ratio)) > 1e-6:
                raise ValueError(f"{name} ({value} s) must be a whole number of traffic steps ({self.traffic.dt_s} s)")
        from .bridge.turbulence import window_margin

        tb = self.turbulence
        margin = window_margin(self.traffic.dt_s, tb.dt_s)
        if tb.segment_s > 0 and tb.overlap_samples + margin > tb.segment_samples:
            raise ValueError(
                f"turbulence.segment_s = {tb.segment_s:g} s leaves no room beside the fade "
                f"(turbulence.segment_overlap_s = {tb.segment_overlap_s:g} s) for one traffic step "
                f"({self.traffic.dt_s:g} s): allowed segment_s >= segment_overlap_s + {margin * tb.dt_s:g} s"
            )
        if self.aero.model == "unsteady":
            if self.solver.deck_aero_step != "multirate":
                raise ValueError(
                    f'aero.model = "unsteady" is stepped by the multi-rate step: solver.deck_aero_step = '
                    f'"{self.solver.deck_aero_step}" is not allowed with it (allowed: "multirate")'
                )
            for name in mechanisms.QUASI_STEADY_ONLY:
                if getattr(self.mechanisms, name):
                    raise ValueError(
                        f'aero.model = "unsteady" does not carry mechanisms.{name} (it is quasi-steady): '
                        f"mechanisms.{name} = true is not allowed with it (allowed: false)"
                    )
        op = self.operation
        if op.wind_responsive and not self.wind.enabled:
            raise ValueError(
                "operation.wind_responsive = true needs the wind (wind.enabled = true): the anemometer reads it"
            )
        if op.gust_window_s > op.mean_window_s:
            raise ValueError(
                f"operation.gust_window_s = {op.gust_window_s:g} s is longer than operation.mean_window_s = "
                f"{op.mean_window_s:g} s (the gust is the largest short mean within the mean's window)"
            )
        for k, incident in enumerate(self.traffic.incidents):
            if incident.start_s >= self.duration_s:
                raise ValueError(
                    f"traffic.incidents[{k}].start_s = {incident.start_s:g} s: after the recorded window "
                    f"(allowed 0 <= start_s < duration_s = {self.duration_s:g} s)"
                )
        earliest = -(self.traffic.warmup_s + self.solver.run_up_s)
        for k, closure in enumerate(self.traffic.lane_closures):
            if not earliest <= closure.start_s < self.duration_s:
                raise ValueError(
                    f"traffic.lane_closures[{k}].start_s = {closure.start_s:g} s: outside the simulated time "
                    f"(allowed -(traffic.warmup_s + solver.run_up_s) = {earliest:g} <= start_s < duration_s = "
                    f"{self.duration_s:g} s)"
                )
        _check_closures(self.traffic.lane_closures, self.traffic.incidents)
        return self

    def check_open_for_traffic(self) -> None:
        """Refuse traffic in a wind that may be above the closure speed.

        Called when a run with traffic (T, WT) or the ``traffic`` command is planned, not
        when the file is read: a scenario whose wind is above closure is a legitimate
        wind-only (W) scenario.

        Raises
        ------
        BridgeClosedError
            ``wind.mean_speed_ms`` or the top of ``wind.speed_range_ms`` [m/s] is above
            ``wind.closure_speed_ms``, with traffic enabled and a demand above zero.
        """
        if not (self.traffic.enabled and self.traffic.hourly_volume() > 0):
            return
        w = self.wind
        if w.mean_speed_ms is not None:
            w.check_open(w.mean_speed_ms)
        elif w.speed_range_ms is not None and w.speed_range_ms[1] > w.closure_speed_ms:
            raise BridgeClosedError(
                f"bridge closed: wind.speed_range_ms reaches {w.speed_range_ms[1]} m/s, above "
                f"the closure speed {w.closure_speed_ms} m/s; no traffic is allowed on the deck "
                "(lower wind.speed_range_ms, or run scenario W only: --scenario W)"
            )


#: pydantic's error types of a value of the wrong type (strict mode), and what a string
#: given for one would be written as
_TYPE_ERRORS = {"float_type": "a number", "int_type": "a whole number", "bool_type": "true or false"}


def _format_errors(err: ValidationError, source: str) -> str:
    lines = [f"{source}: invalid scenario ({err.error_count()} problem(s))"]
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            lines.append(f"  {loc}: unknown key")
        elif not loc or e["type"] == "value_error":
            lines.append(f"  {loc + ': ' if loc else ''}{msg}")
        elif e["type"] in _TYPE_ERRORS:  # a wrong type: say what was given, as TOML calls it
            got = e.get("input")
            lines.append(f"  {loc}: {msg} (got {got!r}, {_kind(got, _TYPE_ERRORS[e['type']])})")
        else:
            got = e.get("input")
            got = "" if isinstance(got, dict) else f" (got {got!r})"
            lines.append(f"  {loc}: {msg}{got}")
    return "\n".join(lines)


def _check_closures(closures, incidents) -> None:
    """Closures the network and SUMO can carry out as meant: split points apart from each
    other and from the window's ends, no lane closed twice at once, never both lanes of a
    stretch, no incident in a closed lane while it is closed."""
    lo, hi = -P.NETWORK_WINDOW_MARGIN_M, P.DECK_LENGTH_M + P.NETWORK_WINDOW_MARGIN_M
    gap = P.MIN_SPLIT_SPACING_M
    ends = sorted({(float(x), k) for k, c in enumerate(closures) for x in (c.x_start_m, c.x_end_m)})
    for x, k in ends:
        if x - lo < gap or hi - x < gap:
            raise ValueError(
                f"traffic.lane_closures[{k}]: an end at {x:g} m lies within {gap:g} m of the bridge edge's end "
                f"(allowed {lo + gap:g} .. {hi - gap:g} m)"
            )
    for (xa, ka), (xb, kb) in zip(ends, ends[1:]):
        if 0.0 < xb - xa < gap:
            raise ValueError(
                f"traffic.lane_closures[{ka}] and [{kb}]: ends at {xa:g} and {xb:g} m are closer than {gap:g} m "
                "(give the same position or keep them apart: each end splits the road network there)"
            )

    def meet(a0, a1, b0, b1):
        return a0 < b1 and b0 < a1

    for i, a in enumerate(closures):
        a_end = a.start_s + a.duration_s
        for j in range(i + 1, len(closures)):
            b = closures[j]
            if a.direction != b.direction or not meet(a.x_start_m, a.x_end_m, b.x_start_m, b.x_end_m):
                continue
            if not meet(a.start_s, a_end, b.start_s, b.start_s + b.duration_s):
                continue
            what = "close the same lane" if a.lane == b.lane else "close both lanes"
            raise ValueError(
                f"traffic.lane_closures[{i}] and [{j}] {what} of {a.direction} over the same stretch at the same "
                "time (allowed: one closure a lane at a time; one lane of a carriageway left open)"
            )
        for m, inc in enumerate(incidents):
            in_stretch = a.x_start_m <= inc.x_m <= a.x_end_m
            if inc.direction == a.direction and inc.lane == a.lane and in_stretch:
                if meet(inc.start_s, inc.start_s + inc.duration_s, a.start_s, a_end):
                    raise ValueError(
                        f"traffic.incidents[{m}] stands in lane {inc.lane} at {inc.x_m:g} m while "
                        f"traffic.lane_closures[{i}] closes it (SUMO cannot insert a vehicle in a closed lane)"
                    )


def scenario_from_dict(data: dict, source: str = "scenario") -> Scenario:
    """Validate a plain dict into a :class:`Scenario`; errors name every bad key."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        closed = [e for e in err.errors() if "bridge closed" in str(e.get("msg", ""))]
        message = _format_errors(err, source)
        raise (BridgeClosedError if closed else ScenarioError)(message) from None


#: Keys of a scenario file that replace others of their section, each with the keys it
#: replaces: given together, the first would win and the others be ignored without a
#: word. Checked in the file (:func:`load_scenario`), not in :class:`Scenario`, whose dumps
#: hold every key (a variant of a scenario may set ``hourly_flow_veh_h`` over a file's
#: ``daily_volume``, bridgesim.studies.worst_case.state_variant). ``wind.mean_speed_ms`` and
#: ``wind.speed_range_ms`` are refused together by :class:`WindConfig` itself.
REPLACING_KEYS = (
    ("traffic", "hourly_flow_veh_h", ("daily_volume", "profile", "hour", "eastbound_share")),
    (
        "bridge",
        "modal_file",
        ("structure", "pylon_vertical_bearing", "pylon_longitudinal_stiffness_n_per_m", "longitudinal_buffers"),
    ),
)


def _check_replacing_keys(data: dict, source: str) -> None:
    """Refuse a file's key given beside a key that replaces it (:data:`REPLACING_KEYS`)."""
    for section, key, replaced in REPLACING_KEYS:
        table = data.get(section)
        if not isinstance(table, dict) or key not in table:
            continue
        given = [k for k in replaced if k in table]
        if given:
            others = ", ".join(f"{section}.{k}" for k in given)
            raise ScenarioError(
                f"{source}: {section}.{key} and {others} are given together, but {section}.{key} replaces "
                f"{', '.join(replaced)} (they would be ignored); give one or the other"
            )


def _read_scenario_file(path: str | Path) -> dict:
    """The data of a TOML scenario file, as written (not validated).

    A byte-order mark at the start (as some Windows editors write UTF-8) is skipped.

    Raises
    ------
    ScenarioError
        The path is missing, a folder or not a regular file; the file cannot be read, is
        not UTF-8 or not TOML, or holds no key at all.
    """
    path = Path(path)
    if path.is_dir():
        raise ScenarioError(f"{path}: is a folder, not a scenario file; give the path of a scenario .toml file")
    if not path.exists():
        raise ScenarioError(f"{path}: scenario file not found")
    if not path.is_file():  # a device, a pipe (/dev/stdin), a socket
        raise ScenarioError(
            f"{path}: not a regular file (a device, pipe or socket); give the path of a scenario .toml file on disk"
        )
    try:
        # utf-8-sig: a leading BOM is not TOML (tomllib reports "Invalid statement" at 1:1)
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: not valid TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise ScenarioError(f"{path}: not a UTF-8 text file ({err.reason} at byte {err.start})") from None
    except OSError as err:
        raise ScenarioError(f"{path}: cannot be read ({err.strerror})") from None
    if not data:  # every key has a default: an empty file would start the whole default study
        raise ScenarioError(
            f"{path}: the scenario file is empty (no key, only blank lines or comments); give the keys that "
            'differ from the defaults, e.g. name = "case3", duration_s = 600.0 and a [wind] table '
            "(scenarios/smoke.toml is an example)"
        )
    return data


def load_scenario(path: str | Path, overrides: dict | None = None) -> Scenario:
    """Read and validate a TOML scenario file, with optional overrides merged on top.

    Parameters
    ----------
    path : str or Path
        The TOML file (:func:`_read_scenario_file`).
    overrides : dict, optional
        Values over the file's (the command line's ``--duration``, ``--wind``), merged with
        :func:`merge`.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        The file cannot be read (:func:`_read_scenario_file`), gives a key beside one that
        replaces it (:data:`REPLACING_KEYS`), or is not a valid scenario on its own; or the
        overrides make it invalid. The file is validated before the overrides are merged,
        so that an override does not hide a bad value of the file (``--duration 30`` over
        ``duration_s = -5``); its problems are reported alone.
    """
    data = _read_scenario_file(path)
    source = str(path)
    _check_replacing_keys(data, source)
    scenario = scenario_from_dict(data, source=source)
    if not overrides:
        return scenario
    return scenario_from_dict(merge(data, overrides), source=source)


def merge(base: dict, extra: dict) -> dict:
    """Recursive dict merge, ``extra`` winning."""
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


__all__ = [
    "Scenario",
    "TrafficConfig",
    "WindConfig",
    "TurbulenceConfig",
    "AeroConfig",
    "RoadConfig",
    "VehiclesConfig",
    "MechanismsConfig",
    "IncidentConfig",
    "OperationConfig",
    "ClassBan",
    "BridgeConfig",
    "SolverConfig",
    "OutputConfig",
    "ScenarioError",
    "BridgeClosedError",
    "load_scenario",
    "scenario_from_dict",
    "merge",
]
