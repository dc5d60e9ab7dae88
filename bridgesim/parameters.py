"""Every default figure bridgesim uses, in one place, with its source.

Every figure carries a grade:

* ``[P]`` primary or operator source,
* ``[S]`` secondary source (encyclopaedia, news, contractor),
* ``[B]`` the IABSE TG3.1 bridge-aerodynamics benchmark (Great Belt section),
* ``[A]`` an assumption made here for a missing figure, with the reasoning.

Modules take their defaults from here; the scenario schema (:mod:`bridgesim.config`)
exposes each one so a TOML file can override it. Nothing else in the package should
carry a physical literal that is not derived from these.
"""

from __future__ import annotations

import math

# ---------------------------------------------------------------------------
# Physical constants
# ---------------------------------------------------------------------------
#: Standard gravity [m/s^2].
GRAVITY = 9.80665

# ---------------------------------------------------------------------------
# Bridge geometry (Great Belt East Bridge)
# ---------------------------------------------------------------------------
#: Side, main, side span lengths [m]. [P] Larsen 1993, J. Wind Eng. Ind. Aerodyn. 48.
SPANS_M = (535.0, 1624.0, 535.0)
#: Length of the continuous suspended deck between anchor blocks [m]. Derived from SPANS_M.
DECK_LENGTH_M = sum(SPANS_M)
#: Midspan position from the west anchorage [m].
MIDSPAN_X_M = SPANS_M[0] + SPANS_M[1] / 2.0
#: The deck points engineers read, from the west anchorage [m]; every output station grid
#: and envelope grid holds them exactly (bridgesim.results.tables.deck_grid). Derived from SPANS_M.
KEY_POINTS_X_M = {
    "west_anchorage": 0.0,
    "west_side_span_mid": SPANS_M[0] / 2.0,
    "west_pylon": SPANS_M[0],
    "main_span_quarter_west": SPANS_M[0] + SPANS_M[1] / 4.0,
    "midspan": MIDSPAN_X_M,
    "main_span_quarter_east": SPANS_M[0] + 3.0 * SPANS_M[1] / 4.0,
    "east_pylon": SPANS_M[0] + SPANS_M[1],
    "east_side_span_mid": SPANS_M[0] + SPANS_M[1] + SPANS_M[2] / 2.0,
    "east_anchorage": DECK_LENGTH_M,
}

# ---------------------------------------------------------------------------
# Road network around the deck (bridgesim/traffic/sumo_net/*.xml must agree; tests check it)
# ---------------------------------------------------------------------------
#: Length of the SUMO "bridge" edge beyond each anchorage [m]. [A] chosen so that a
#: vehicle's full length (<= 16.5 m) plus any entry margin up to
#: MAX_ENTRY_MARGIN_M is on one edge while it can load the deck.
NETWORK_WINDOW_MARGIN_M = 200.0
#: Shortest lane closure [m]. [A] a stretch shorter than a long vehicle is not a closure
#: SUMO's lane changing can see in time.
MIN_CLOSURE_LENGTH_M = 20.0
#: Least distance between two split points of the window edges, and between a split and the
#: window's ends [m]. [A] netconvert stretches a shorter edge to a minimum length of its
#: own, and the lane positions would no longer be the geometry's.
MIN_SPLIT_SPACING_M = 1.0
#: Largest entry/exit margin a scenario may ask for [m]. [A] window margin less a
#: longest-vehicle length and a safety allowance for the 0.1 m junction lanes.
MAX_ENTRY_MARGIN_M = 150.0
#: Approach road length from the departure point to the window node [m]. [A] >= 1.5 km
#: so that inserted traffic reaches car-following equilibrium before the deck.
APPROACH_LENGTH_M = 1600.0
#: Exit road length after the window node [m]. [A] see bridgesim/traffic/sumo_net/greatbelt.nod.xml.
EXIT_LENGTH_M = 300.0
#: Lane width [m]. [A] 3.75 m, the usual motorway lane width.
LANE_WIDTH_M = 3.75
#: Median width between the carriageways [m]. [A]
MEDIAN_WIDTH_M = 2.0
#: Lateral offset y of each lane centre from the deck centreline [m], indexed
#: [direction][SUMO lane index]; direction 0 = eastbound (+x), 1 = westbound (-x).
#: SUMO lane 0 is the slow (right) lane. +y is downwind (north for the default wind from
#: the south). Eastbound keeps right = south = windward. [A] from the lane and median
#: widths above.
LANE_CENTRE_Y_M = (
    (-(MEDIAN_WIDTH_M / 2 + 1.5 * LANE_WIDTH_M), -(MEDIAN_WIDTH_M / 2 + 0.5 * LANE_WIDTH_M)),
    (+(MEDIAN_WIDTH_M / 2 + 1.5 * LANE_WIDTH_M), +(MEDIAN_WIDTH_M / 2 + 0.5 * LANE_WIDTH_M)),
)

# ---------------------------------------------------------------------------
# Traffic demand
# ---------------------------------------------------------------------------
#: Vehicle classes, in the order used for the integer class index everywhere.
VEHICLE_CLASSES = ("car", "van", "bus", "truck_unloaded", "truck_loaded")
#: Study volume, both directions [veh/day]. Study; [P] operator record 56,291 (31 Jul 2021).
DAILY_VOLUME_VEH = 56_000.0
#: Share of the daily volume travelling eastbound [-]. [A] symmetric over a day.
EASTBOUND_SHARE = 0.5
#: Class composition [-]. [P] the operator's (Sund & Baelt) composition of January-August
#: 2019: passenger vehicles 88.4 %, lorries 11.3 %, buses 0.37 %. [A] the passenger class
#: split into cars and vans, and the lorries 40/60 unloaded/loaded.
CLASS_SHARES = {
    "car": 0.800,
    "van": 0.084,
    "bus": 0.004,
    "truck_unloaded": 0.045,
    "truck_loaded": 0.067,
}
#: Hourly profiles: fraction of the daily volume in each hour 0..23.
#: "flat" is the average hour. "weekday" [A]: a two-peak commuter shape in percent of the
#: day whose morning and afternoon peak hours each carry 7.5 % (an assumed peak-hour share
#: of a weekday's traffic).
_WEEKDAY_PERCENT = (
    0.6,
    0.4,
    0.3,
    0.3,
    0.6,
    1.6,
    4.5,
    7.5,
    7.0,
    6.6,
    6.2,
    6.4,
    6.2,
    6.2,
    5.8,
    6.6,
    7.5,
    7.2,
    5.4,
    4.2,
    3.2,
    2.6,
    1.9,
    1.2,
)
HOURLY_PROFILES = {
    "flat": tuple(1.0 / 24.0 for _ in range(24)),
    "weekday": tuple(v / sum(_WEEKDAY_PERCENT) for v in _WEEKDAY_PERCENT),
}
#: Peak-hour flow per direction (eastbound, westbound) [veh/h], for the traffic state
#: "peak" (scenario key ``traffic.hourly_flow_veh_h``). Westbound [S]: the operator's record
#: hour, 2,920 veh/h westbound through the toll plaza, with about 3,000 veh/h called "close
#: to the maximum capacity" (Sund & Baelt quoted by TV2 Fyn, "Ny hastighedsgraense paa 80",
#: April 2019); the toll plaza feeds the bridge's two westbound lanes, so that is the most
#: the westbound carriageway has carried. Eastbound [A]: the record day's mean hourly flow
#: per direction (61,528 veh on 7 August 2022 [P] Sund & Baelt, over 24 h and two
#: directions): no directional split of a peak hour was found.
PEAK_HOUR_FLOW_VEH_H = (61_528.0 / 48.0, 2_920.0)
#: The traffic states of the worst-combination search (bridgesim.studies.worst_case), each as the
#: scenario keys it sets in the ``traffic`` section (a state of one's own, any keys of that
#: section, goes through the Python API, ``worst_case.state_variant``; an incident or a
#: lane closure given without ``start_s`` and ``duration_s`` lasts the whole run: the
#: incident the record, the closure from the start of the warm-up). [A] chosen to span what a bridge operator meets:
#: - "free": the scenario's own demand (the study's 56,000 veh/day at the flat profile),
#:   free flow at the wind rule's limit;
#: - "peak": the record peak hour, PEAK_HOUR_FLOW_VEH_H per direction;
#: - "incident": a loaded truck broken down in the eastbound (windward) slow lane at
#:   midspan for the whole record, at the scenario's demand: the queue SUMO forms behind it;
#: - "congested": the peak hour with the westbound slow lane closed just past the west
#:   anchorage (x -150 to -60 m, off the deck) from the start of the warm-up, which is
#:   CONGESTION_WARMUP_S long, so that the queue behind the merge already stands on most of
#:   the westbound deck when the record begins (a bottleneck downstream of the bridge).
CONGESTION_WARMUP_S = 600.0
TRAFFIC_STATES = {
    "free": {},
    "peak": {"hourly_flow_veh_h": list(PEAK_HOUR_FLOW_VEH_H)},
    "incident": {
        "incidents": [
            {"direction": "eastbound", "lane": 0, "x_m": MIDSPAN_X_M, "start_s": 0.0, "vclass": "truck_loaded"}
        ]
    },
    "congested": {
        "hourly_flow_veh_h": list(PEAK_HOUR_FLOW_VEH_H),
        "warmup_s": CONGESTION_WARMUP_S,
        "lane_closures": [{"direction": "westbound", "lane": 0, "x_start_m": -150.0, "x_end_m": -60.0}],
    },
}
#: Motorway capacity per lane at free-flow speeds of 70 mph (113 km/h) and above [pc/h]:
#: [S] Highway Capacity Manual 2010, basic freeway segments (2,400 pc/h/ln; 2,300 at
#: 60 mph). Read against the simulated capacity (docs/traffic_states.md), not used by the
#: simulation.
HCM_CAPACITY_PC_PER_H_LANE = 2_400.0
#: Probability of departing in the slow (right) lane, by class [-]. [A] heavy vehicles
#: keep right; light vehicles use both lanes; SUMO's lane-change model redistributes them
#: on the 1.8 km before the deck anyway.
SLOW_LANE_DEPART_PROBABILITY = {
    "car": 0.55,
    "van": 0.65,
    "bus": 0.9,
    "truck_unloaded": 0.95,
    "truck_loaded": 0.95,
}
#: Speed-limit rule by mean wind speed: (lower U [m/s], upper U [m/s], limit [km/h]).
#: Study (operator's regime); above the last upper bound the bridge closes [P].
WIND_SPEED_RULES = ((0.0, 15.0, 110.0), (15.0, 20.0, 90.0), (20.0, 25.0, 70.0))
#: Mean wind speed above which the bridge is closed to traffic [m/s]. [P] operator.
CLOSURE_WIND_SPEED_MS = 25.0
#: Wind-responsive operation during a run (scenario key ``operation.wind_responsive``;
#: bridgesim.traffic.operation). Off by default: a run's limit stays that of the realisation's mean
#: wind, as before. [A] off, the earlier behaviour.
WIND_RESPONSIVE_OPERATION = False
#: Where the anemometer reads the simulated wind, from the west anchorage [m]. [A] midspan
#: (the operator's instrument positions were not found).
ANEMOMETER_X_M = 535.0 + 1624.0 / 2.0
#: Averaging time of the mean wind the rule table reads [s]. [S] the 10-minute mean of WMO
#: practice (WMO No. 8), the mean the speed rules are stated in.
ANEMOMETER_MEAN_WINDOW_S = 600.0
#: Averaging time of a gust [s]. [S] WMO's 3-second gust (the largest 3 s mean within the
#: mean's 10 minutes); reported beside each decision, not acted on.
ANEMOMETER_GUST_WINDOW_S = 3.0
#: How long a sign holds before it may relax again [s] (a higher limit, reopening, lifting a
#: ban; tightening acts at once). [A] 300 s: the operator's practice was not found; with
#: none, a 10-minute mean hovering at 15 m/s switched 90 -> 110 -> 90 km/h within 12 s.
OPERATION_HOLD_S = 300.0

# ---------------------------------------------------------------------------
# SUMO vehicle types (car-following, geometry, speed caps)
# ---------------------------------------------------------------------------
#: Wiedemann model parameters shared by all classes. SUMO defaults: security 0.5 and
#: estimation 0.5 give a net standstill gap of 2.0 m, equal to W74's ax = 2.0 m (SUMO
#: source; PTV manual). minGap = 0 because SUMO adds minGap on top of the model's own
#: standstill distance (reported as an open issue in SUMO's tracker; minGap = 0 is the usual
#: workaround).
WIEDEMANN = {"security": 0.5, "estimation": 0.5, "minGap": 0.0}
#: The net gap between standing vehicles those parameters give [m]: the jam density's
#: spacing is a vehicle's length plus this (bridgesim.traffic.traffic_states.jam_density). SUMO's
#: Wiedemann sets its standstill distance ax (front to front) to length + 1 + 2 security
#: (MSCFModel_Wiedemann), 2.0 m net at security 0.5, as W74's default ax = 2.0 m ([P] PTV
#: Vissim 2022 online help, Wiedemann 74 parameters). Measured in SUMO's queues: vehicles
#: stand farther apart than ax (tests/test_incidents.py; docs/traffic_states.md).
WIEDEMANN_STANDSTILL_GAP_M = 2.0
#: Net gaps measured between vehicles standing in motorway queues, least and largest [m].
#: [P] Espejel-Garcia et al. 2017 (SCIRP), 82 measurements from aerial images of an
#: expressway in Chihuahua, Mexico: 0.8-4.7 m. Read against the simulated queues
#: (bridgesim.traffic.traffic_states.standing_gaps), not used by the simulation.
MEASURED_STANDSTILL_GAP_RANGE_M = (0.8, 4.7)
#: Per-class SUMO type data: length [m] ([A], as in VEHICLE_MODELS below), speed cap [km/h]
#: (Danish motorway rules [A]: lorries 80, buses 100; light vehicles uncapped below the
#: limit), acceleration / deceleration / emergency deceleration [m/s^2] (SUMO vClass
#: defaults: passenger 2.6/4.5/9, delivery 2.6/4.5/9, bus 1.2/4/7, trailer 1.0/4/7), the SUMO
#: vClass and the speed-factor distribution normc(mean, sd, min, max) [A] (SUMO's default
#: passenger deviation 0.1; heavy vehicles less dispersed, 0.05).
VEHICLE_TYPES = {
    "car": dict(
        length=4.5,
        max_speed_kmh=200.0,
        accel=2.6,
        decel=4.5,
        emergency_decel=9.0,
        vclass="passenger",
        speed_factor=(1.0, 0.1, 0.8, 1.2),
    ),
    "van": dict(
        length=6.0,
        max_speed_kmh=200.0,
        accel=2.6,
        decel=4.5,
        emergency_decel=9.0,
        vclass="delivery",
        speed_factor=(1.0, 0.1, 0.8, 1.2),
    ),
    "bus": dict(
        length=12.0,
        max_speed_kmh=100.0,
        accel=1.2,
        decel=4.0,
        emergency_decel=7.0,
        vclass="bus",
        speed_factor=(1.0, 0.05, 0.9, 1.1),
    ),
    "truck_unloaded": dict(
        length=16.5,
        max_speed_kmh=80.0,
        accel=1.0,
        decel=4.0,
        emergency_decel=7.0,
        vclass="trailer",
        speed_factor=(1.0, 0.05, 0.9, 1.1),
    ),
    "truck_loaded": dict(
        length=16.5,
        max_speed_kmh=80.0,
        accel=1.0,
        decel=4.0,
        emergency_decel=7.0,
        vclass="trailer",
        speed_factor=(1.0, 0.05, 0.9, 1.1),
    ),
}
#: SUMO traffic step [s]. [A] 0.1 s, the step the libsumo measurements were made at.
DT_TRAFFIC_S = 0.1
#: Interpreter switch interval while SUMO steps in its own thread [s] (Python's default is
#: 5 ms). [A] 0.5 ms, about one libsumo step at the study demand. Measured: a pure-Python
#: loop beside SUMO's warm-up ran 10x slower than alone at 5 ms, 2.8x at 0.5 ms, 1.8x at
#: 0.2 ms; a 600 s Case 3 WT run's set-up took 2.40 / 2.12 / 2.09 s, the run 12.50 /
#: 12.25 / 12.31 s (the stepping loop is bound by the solver, not the lock).
TRAFFIC_THREAD_SWITCH_INTERVAL_S = 0.0005
#: Duration of a lane change [s]; with it lateral positions move continuously.
#: [A] 3 s (SUMO's default of 0 changes lane within one step: a lateral jump of a lane width).
LANE_CHANGE_DURATION_S = 3.0
#: Traffic warm-up before t = 0 [s]. [A] long enough for the first vehicles to cross the
#: 1.8 km approach and the 2.7 km deck at 70 km/h (4.5 km / 19.4 m/s = 232 s) with margin.
TRAFFIC_WARMUP_S = 300.0
#: Margin before and after the deck inside which vehicles are reported [m]. [A]
ENTRY_MARGIN_M = 100.0

# ---------------------------------------------------------------------------
# Bridge structure (default modal model, bridgesim.bridge.greatbelt)
# ---------------------------------------------------------------------------
#: Main-span cable sag [m]: sag/span = 1/9. [P] Larsen 1993.
CABLE_SAG_M = SPANS_M[1] / 9.0
#: Mass per unit length of the whole suspended structure (deck + cables + hangers) [kg/m]. [B]
MASS_PER_LENGTH = 22_740.0
#: Mass moment of inertia per unit length [kg m^2/m]. [B]
INERTIA_PER_LENGTH = 2.47e6
#: Steel area of one main cable [m^2]: 18,648 wires of 5 mm. [S] wire count; area [A].
CABLE_AREA_M2 = 18_648 * math.pi * 0.005**2 / 4
#: Young's modulus of parallel-wire cable steel [Pa]. [A] 195-200 GPa; upper value.
CABLE_MODULUS_PA = 200e9
#: Density of cable steel [kg/m^3], for the share of the mass that is cable. [A] steel.
CABLE_STEEL_DENSITY = 7850.0
#: Transverse distance between the two cable planes [m]. [A]
CABLE_SPACING_M = 27.0
#: Height of the cable above the deck at midspan (shortest hanger) [m]. [A] cable low point
#: about 73.6 m above sea (254 m pylon minus the 180.4 m sag), deck about 70 m.
CABLE_MIDSPAN_CLEARANCE_M = 3.6
#: Height of the cable above the deck at the anchor blocks [m]. [A]
CABLE_ANCHOR_CLEARANCE_M = 3.0
#: Shortest hanger length used for the lateral hanger stiffness [m]. [A] guards the
#: pendulum stiffness m g / l against the near-zero hangers at midspan.
MIN_HANGER_LENGTH_M = 2.0
#: Structural damping ratio, every mode [-]. Study (the benchmark [B] uses 0.3 %).
STRUCTURAL_DAMPING = 0.005
#: Calibration targets [Hz]: first symmetric vertical, torsional, lateral. [B]
TARGET_FREQUENCIES_HZ = {"vertical": 0.100, "torsional": 0.278, "lateral": 0.052}
#: Number of modes kept by default. Study.
N_MODES = 30
#: Beam elements per span (side, main, side) of the default FE mesh. [A] ~12.2 m, half the
#: ~24.5 m hanger spacing (212 hangers); converged to < 1e-5 in the first 10 frequencies.
ELEMENTS_PER_SPAN = (44, 132, 44)

# Support conditions and the cables' own motion (bridgesim.bridge.suspension; docs/structure.md)
#: The structural model of the default bridge: "cable_dofs" (bridgesim.bridge.suspension: the
#: cables' vertical, lateral and longitudinal motion and the deck's longitudinal motion as
#: degrees of freedom, extensible hangers, the support conditions below) or
#: "deflection_theory" (the earlier model: cables tied to the deck by inextensible hangers,
#: laterally massless and condensed, the deck held at the pylons). Study.
BRIDGE_STRUCTURE = "cable_dofs"
#: Vertical bearings under the deck at the pylons. [A] none: the suspended deck is
#: "continuous between the anchor blocks" [P] Larsen 1993 and "suspended in the two main
#: cables from anchor block to anchor block" [P] A/S Storebaelt (storebaelt360.dk, the East
#: Bridge); the only bearings the operator names are the approach spans' sliding bearings on
#: their piers and the anchor blocks' spherical hinges ([S] Cividini, the anchor-block
#: contractor). A deck free vertically at the pylons is free in torsion there too (no
#: vertical reactions at its edges).
PYLON_VERTICAL_BEARING = False
#: Lateral bearings (wind shoes) of the deck at the pylons. [A] yes: the deck passes between
#: the pylon legs and must take the lateral wind load to them; not found in a source.
PYLON_LATERAL_BEARING = True
#: The deck's longitudinal support at the anchor blocks under dynamic loads: "locked" (held)
#: or "free". [P] Sund & Baelt (the buffers' renovation, c. 2019): four hydraulic buffers,
#: two in each anchor block, damp the deck's movement from wind and traffic (a run of hard
#: braking) and let it lengthen with temperature (up to 1.6 m between the hottest and the
#: coldest day; 32 mm/degC [S] the renovator). Shock transmitters of this kind pass slow
#: motion and lock under fast motion ([S] Cividini: "shock transmitters ... limit the
#: bridge's longitudinal oscillations caused by the wind or by the normal operating
#: loads"), so for vibrations (0.05-1 Hz) the deck is held: "locked". Capacity, stroke and
#: locking velocity were not found; "free" bounds the other side.
LONGITUDINAL_BUFFERS = "locked"
#: Axial stiffness E A of one hanger [N]. [S] locked-coil ropes of 65, 75 and 98 mm
#: (Wirelock, the socket supplier: 212 hangers); [A] the middle size, a locked-coil fill
#: factor of 0.88 and E = 160 GPa: 0.88 pi 0.075^2 / 4 x 160e9.
HANGER_AXIAL_STIFFNESS_N = 0.88 * math.pi * 0.075**2 / 4 * 160e9
#: Metallic area of that hanger [m^2], the area its stress is taken over
#: (bridgesim.bridge.details). [A] as HANGER_AXIAL_STIFFNESS_N: 0.88 pi 0.075^2 / 4.
HANGER_AREA_M2 = 0.88 * math.pi * 0.075**2 / 4
#: Hanger spacing along each cable [m]. [S] 212 hangers, 106 per cable; [A] 24.5 m, the
#: 24-25 m the count suggests with shorter panels at the pylons and anchor blocks (106
#: hangers evenly over the 2,694 m deck would be 25.2 m apart), as 2694 / 110.
HANGER_SPACING_M = DECK_LENGTH_M / 110.0
#: Longitudinal stiffness of a pylon top (both legs) against the cable saddles [N/m].
#: [A] two hollow concrete legs of about 10 x 7 m with 1 m walls (I = 370 m^4 each at the
#: base, half that as the mean over the taper), E = 40 GPa, cantilevers of 254 m:
#: 3 E I / h^3 = 3 x 40e9 x 370 / 254^3. Two orders below the side-span cables' axial
#: stiffness (2 E_c A_c / 560 m = 2.6e8 N/m), so the saddles move almost freely with the
#: cable. The figure matters to the calibration: how freely the saddles move decides how
#: much of the main cable's stretch the side spans share, so x10 (2.7e7 N/m) leaves the
#: calibrated EI_vertical a twelfth and the first antisymmetric vertical mode at 0.0906
#: instead of 0.0953 Hz (docs/structure.md); a pylon section from the drawings would fix it.
PYLON_LONGITUDINAL_STIFFNESS_N_PER_M = 3 * 40e9 * 370.0 / 254.0**3
#: Least share of a mode's kinetic energy in the deck's own motion (h, p, alpha) for the
#: default model to keep it [-]. [A] 2 %: a mode below it is a cable swinging on its own
#: (side-span cable modes have 0.0 %), driven by no deck load; kept, it would only cost
#: the solver a mode. The cable-local main-span lateral modes (12-16 % in the deck) stay.
MIN_DECK_SHARE_OF_A_MODE = 0.02

# ---------------------------------------------------------------------------
# Wind (bridgesim.bridge.turbulence)
# ---------------------------------------------------------------------------
#: Along-wind turbulence intensity I_u [-]. Study.
TURBULENCE_INTENSITY_U = 0.10
#: I_v / I_u and I_w / I_u [-]. [A] common ESDU / EN 1991-1-4 ratios.
INTENSITY_RATIO_V = 0.75
INTENSITY_RATIO_W = 0.5
#: Along-wind integral length scale xL_u [m]. [A] EN 1991-1-4 over sea at 70 m.
LENGTH_SCALE_U_M = 200.0
#: xL_v = xL_u / 4, xL_w = xL_u / 12 [m]. [A]
LENGTH_SCALE_V_M = LENGTH_SCALE_U_M / 4.0
LENGTH_SCALE_W_M = LENGTH_SCALE_U_M / 12.0
#: Davenport decay coefficients along the span for u, v, w [-]. [A] published examples.
DAVENPORT_DECAY = {"u": 7.0, "v": 7.0, "w": 6.5}
#: Deck height above the sea [m]. [A] (for reference; the spectra use the length scales).
DECK_HEIGHT_M = 70.0
#: Wind time step [s]. [A] 10 Hz resolves the structural modes (< 1 Hz) and the vehicles'
#: wind-excited body modes are not modelled.
DT_WIND_S = 0.1
#: Wind points along the deck [-], chosen by convergence [C: bridgesim buffeting
#: scenarios/case3.toml --grid-study --points 135, docs/buffeting.md]: 537 points (5.03 m apart) is the
#: coarsest grid at which the midspan RMS of h, p and alpha changes by less than 2 %
#: against a grid twice as fine at the cases' middle winds 12.5, 17.5 and 22.5 m/s
#: (torsion is the slowest: -1.3 % at 12.5 m/s; at 10 m spacing -4.8 %). The exponential
#: coherence has a cusp at zero separation that a point grid resolves only as its spacing
#: falls well below the vertical turbulence length scale (xL_w = 16.7 m). The earlier
#: default, 135 points (20 m), overstated the torsional RMS by 9-23 % (against 2.5 m).
N_WIND_POINTS = 537
#: Segments of the turbulence record [s]; 0 (the default) generates the record whole.
#: [A] A segmented record (bridgesim.bridge.turbulence.SegmentedWind) holds one segment at a time,
#: so a realisation's memory no longer grows with its duration; its lowest frequency is
#: 1/(segment + fade) instead of 1/(run-up + duration), and it is a different realisation of
#: the same spectra and coherence, so it is off unless asked for. 600 s, the averaging time of
#: the mean wind speed, is the natural choice when it is on.
TURBULENCE_SEGMENT_S = 0.0
#: Fade from one segment into the next [s]. [A] The correlation of two samples tau apart
#: inside a fade is R(tau) cos(pi tau / (2 fade)): at the along-wind integral time
#: xL_u / U (10 s at 20 m/s, 20 s at 10 m/s) a 120 s fade keeps 99.1 % / 96.6 % of it, and
#: beyond the fade the two segments are uncorrelated where R(120 s) < exp(-6) at 20 m/s.
TURBULENCE_SEGMENT_OVERLAP_S = 120.0

# ---------------------------------------------------------------------------
# Deck aerodynamics (bridgesim.bridge.aero)
# ---------------------------------------------------------------------------
#: Air density [kg/m^3]. [B] (EN 1991-1-4 uses 1.25).
AIR_DENSITY = 1.22
#: Deck width B, the reference length of all coefficients [m]. [S]
DECK_WIDTH_M = 31.0
#: Depth the source's drag coefficient refers to [m]. [B] (the deck itself is 4.3 m deep [S]).
DRAG_REFERENCE_DEPTH_M = 4.0
#: Static coefficients of the Great Belt box at alpha = 0 and slopes per radian. [B] IABSE
#: TG3.1 benchmark. Drag per depth D (converted to per B in bridgesim.bridge.aero).
GREATBELT_COEFFICIENTS = {
    "C_D_per_depth": 0.5968,
    "dC_D_per_depth": 2.0925,
    "C_L": 0.067,
    "dC_L": 4.37,
    "C_M": 0.028,
    "dC_M": 1.17,
}
#: Range of the default (linear-fit) table [deg]: the linear fit is not extended beyond it.
GREATBELT_TABLE_RANGE_DEG = 10.0
#: Positions of the reference points of drag, lift and moment downstream of the shear
#: centre, in deck widths (m_D, m_L, m_M) [-]. [A] 0: the plain quasi-steady model in which
#: the rotation rate does not enter the angle of attack.
REFERENCE_POINT_OFFSETS = (0.0, 0.0, 0.0)
#: Static angle of attack of the deck [rad]. [A] horizontal deck, horizontal mean wind.
STATIC_ANGLE_RAD = 0.0

# ---------------------------------------------------------------------------
# Vehicle dynamics (bridgesim.vehicles.models) [A] representative values (the study's own vehicle
# sources, Fafard et al. 1997, Xu & Guo 2003 and Tian et al. 2020, were not available):
# body bounce 1-2 Hz, wheel hop 9-13 Hz, EU axle limits, suspension damping 20-30 %.
# Per wheel station (left/right); twin tyres are one station with doubled stiffness.
# Axle positions are distances behind the front bumper [m]; stiffness N/m, damping N s/m.
# ---------------------------------------------------------------------------
#: Tyre damping per wheel station [N s/m]. [A] small (reference: 0-1 kN s/m).
TYRE_DAMPING = 500.0
#: Unilateral tyre-road contact: a tyre pushes but cannot pull, and a wheel whose tyre
#: would be in tension leaves the road (False: bilateral, the linear model's tyre, which may
#: pull, as in the usual vehicle-bridge interaction framework). [A] on, the physics; off
#: reproduces earlier results. Scenario key ``mechanisms.unilateral_tyre_contact``.
UNILATERAL_TYRE_CONTACT = True
#: Static share of the weight on the front axle for the two-axle classes [-]. [A]
FRONT_AXLE_SHARE = {"car": 0.55, "van": 0.50, "bus": 0.35}
#: Distance of the laden truck's tractor's centre of mass behind its front bumper [m]. [A]
#: chosen when both articulated trucks shared one tractor (2.03 m put both within 2 % of
#: their steer and drive targets); the unloaded truck now has its own tractor, whose
#: centre of mass follows from its solo axle split (VEHICLE_MODELS["truck_unloaded"]).
TRACTOR_CG_BEHIND_FRONT_M = 2.03
#: Kerb mass of a 4x2 tractor unit [kg]. [P] 7,130 kg, Volvo FH 460 4x2 weighed in a trade
#: test (transport-online.de, "Schlachtschiff gegen Leichtfuss"; Scania and Volvo test
#: tractors 7,128 and 7,152 kg in VerkehrsRundschau's 2025 Green Truck test). Used for the
#: unloaded articulated truck; the loaded class keeps its own (heavier) tractor.
EMPTY_TRACTOR_KERB_KG = 7_130.0
#: Tare of a tri-axle semitrailer and its empty tridem load [kg]. [P] a weighing example of
#: an empty tri-axle semitrailer (globaltech.fi): 6,400 kg, axles 1,800 / 1,700 / 1,650 kg,
#: so 5,150 kg on the tridem and 1,250 kg on the kingpin; illustrative figures, in line
#: with the usual 6-7.5 t tare of curtain-siders. [A] taken as the default empty trailer.
EMPTY_SEMITRAILER_TARE_KG = 6_400.0
EMPTY_SEMITRAILER_TRIDEM_KG = 5_150.0
#: Solo tractor's front-axle share of its kerb mass [-]. [P] the same example: 5,100 of
#: 7,300 kg on the steer axle (0.70).
TRACTOR_SOLO_FRONT_SHARE = 5_100.0 / 7_300.0
#: Static axle-group loads of the articulated trucks [kg]: steer, drive, tridem. [A] laden:
#: 40 t class at the EU limits; unloaded: the empty tractor and semitrailer above (steer and
#: drive follow from the tractor's solo split and the kingpin load 0.5 m ahead of the
#: drive axle; they are checked, not imposed).
TRUCK_AXLE_TARGETS_KG = {
    "truck_loaded": (7_000.0, 11_000.0, 21_600.0),
    "truck_unloaded": (5_160.0, 3_220.0, EMPTY_SEMITRAILER_TRIDEM_KG),
}
_CAR_AXLES = [
    dict(x=0.9, k_s=25e3, c_s=1.5e3, m_u=40.0, k_t=200e3, track=1.55),
    dict(x=3.5, k_s=22e3, c_s=1.5e3, m_u=40.0, k_t=200e3, track=1.55),
]
_VAN_AXLES = [
    dict(x=0.9, k_s=45e3, c_s=3.0e3, m_u=60.0, k_t=300e3, track=1.70),
    dict(x=4.2, k_s=60e3, c_s=3.0e3, m_u=60.0, k_t=300e3, track=1.70),
]
_BUS_AXLES = [
    dict(x=2.7, k_s=250e3, c_s=15e3, m_u=300.0, k_t=900e3, track=2.0),
    dict(x=8.7, k_s=450e3, c_s=15e3, m_u=500.0, k_t=1800e3, track=2.0),
]
_TRUCK_AXLES = [  # body 0 tractor, body 1 semitrailer (laden)
    dict(x=1.4, k_s=150e3, c_s=8e3, m_u=300.0, k_t=900e3, track=2.0, body=0, group="steer"),
    dict(x=5.2, k_s=500e3, c_s=25e3, m_u=500.0, k_t=1800e3, track=2.0, body=0, group="drive"),
    dict(x=12.1, k_s=400e3, c_s=16e3, m_u=350.0, k_t=900e3, track=2.0, body=1, group="tridem"),
    dict(x=13.4, k_s=400e3, c_s=16e3, m_u=350.0, k_t=900e3, track=2.0, body=1, group="tridem"),
    dict(x=14.7, k_s=400e3, c_s=16e3, m_u=350.0, k_t=900e3, track=2.0, body=1, group="tridem"),
]
#: Suspension of the semitrailer's tridem. [A] air springs with levelling valves, the
#: usual suspension of European semitrailers (Directive 96/53/EC, Annex II, defines the
#: "air or equivalent" suspension that earns the higher axle limits: sprung-mass bounce
#: at most 2.0 Hz laden and mean damping above 20 % of critical; the laden tridem above has
#: 1.77 Hz and 22 %). A levelling valve keeps the ride height, so the spring's gas pressure
#: follows the load while its volume stays the same. Air suspensions carry about half the
#: dynamic load of steel ones ([P] OECD DIVINE 1998); a leaf-sprung empty trailer is the
#: harsher case (bounce about 3 Hz, [P] TRRL RR171) and can be given as an override.
SEMITRAILER_SUSPENSION = "air"
#: Effective area of one trailer air spring [m^2]. [A] a rolling-lobe spring of about
#: 300 mm effective diameter, the size used on 9 t trailer axles (4.5 bar gauge at the
#: laden tridem's 3,250 kg sprung load per wheel station).
AIR_SPRING_EFFECTIVE_AREA_M2 = 0.07
#: Atmospheric pressure [Pa]. Standard atmosphere.
ATMOSPHERIC_PRESSURE_PA = 101_325.0


def air_spring_rate(rate_laden: float, sprung_laden_kg: float, sprung_kg: float) -> float:
    """Stiffness of a levelled air spring at another load [N/m] (gas law at fixed height).

    At constant height and volume the rate of an air spring is proportional to its
    absolute pressure, ``k = n p_abs A_e^2 / V`` (polytropic exponent n, effective area
    A_e, volume V; e.g. Gillespie 1992, *Fundamentals of Vehicle Dynamics*, ch. 6), and
    the gauge pressure carries the load, ``p - p_atm = m g / A_e``. So
    ``k = k_laden (p_atm + m g / A_e) / (p_atm + m_laden g / A_e)``: the spring softens
    with the load but less than in proportion, and the bounce frequency of the empty
    vehicle is higher than laden.

    Examples
    --------
    >>> round(air_spring_rate(400e3, 3250.0, 508.3) / 1e3)  # the empty tridem [kN/m]
    124
    """
    laden = ATMOSPHERIC_PRESSURE_PA + sprung_laden_kg * GRAVITY / AIR_SPRING_EFFECTIVE_AREA_M2
    now = ATMOSPHERIC_PRESSURE_PA + sprung_kg * GRAVITY / AIR_SPRING_EFFECTIVE_AREA_M2
    return rate_laden * now / laden


#: Unsprung mass of a trailer axle, per wheel station [kg]. [A] 350 (700 kg an axle): a
#: trailer axle with its suspension weighs 550-640 kg ([P] DaimlerChrysler TL4/TL5 axles,
#: 514-549 kg bare, 637 kg with suspension, Commercial Motor 13 March 2003), plus wheels
#: and tyres (about 100 kg each), of which the springs and arms are half sprung.
TRAILER_UNSPRUNG_PER_STATION_KG = 350.0
_EMPTY_TRIDEM_SPRUNG_PER_STATION_KG = EMPTY_SEMITRAILER_TRIDEM_KG / 6.0 - TRAILER_UNSPRUNG_PER_STATION_KG
_LADEN_TRIDEM_SPRUNG_PER_STATION_KG = 21_600.0 / 6.0 - TRAILER_UNSPRUNG_PER_STATION_KG
#: The empty semitrailer's tridem: air springs at the empty load (air_spring_rate), the
#: same dampers (linear, as laden: a hydraulic damper does not know the load; its damping
#: ratio is then about 1 on the light body), the same axles and tyres. [A]
_EMPTY_TRIDEM_AXLE = dict(
    k_s=round(air_spring_rate(400e3, _LADEN_TRIDEM_SPRUNG_PER_STATION_KG, _EMPTY_TRIDEM_SPRUNG_PER_STATION_KG), 1),
    c_s=16e3,
    m_u=TRAILER_UNSPRUNG_PER_STATION_KG,
    k_t=900e3,
    track=2.0,
    body=1,
    group="tridem",
)
#: The empty tractor's drive axle: air springs too (the usual rear suspension of a 4x2
#: tractor [A]), by the same law from the laden truck's 11 t drive axle (5,000 kg sprung a
#: station) to the empty truck's 3.2 t; the steer axle keeps its (parabolic leaf) spring,
#: whose load changes from 7.0 to 5.2 t only. [A]
_EMPTY_DRIVE_AXLE = dict(
    _TRUCK_AXLES[1],
    k_s=round(air_spring_rate(500e3, 11_000.0 / 2 - 500.0, 3_220.0 / 2 - 500.0), 1),
)
_EMPTY_TRUCK_AXLES = [_TRUCK_AXLES[0], _EMPTY_DRIVE_AXLE] + [dict(_EMPTY_TRIDEM_AXLE, x=x) for x in (12.1, 13.4, 14.7)]
#: The empty tractor's sprung mass [kg]: kerb mass less its axles' unsprung masses.
_EMPTY_TRACTOR_SPRUNG_KG = EMPTY_TRACTOR_KERB_KG - 2 * (300.0 + 500.0)
#: Its centre of mass behind the front bumper [m], where the solo split is met
#: (steer axle 1.4 m, drive axle 5.2 m behind the front).
_EMPTY_TRACTOR_CG_M = (
    5.2 - 3.8 * (TRACTOR_SOLO_FRONT_SHARE * EMPTY_TRACTOR_KERB_KG - 2 * 300.0) / _EMPTY_TRACTOR_SPRUNG_KG
)
_EMPTY_TRAILER_SPRUNG_KG = EMPTY_SEMITRAILER_TARE_KG - 6 * TRAILER_UNSPRUNG_PER_STATION_KG
#: Vehicle parameter sets by class. Bodies: sprung mass [kg], pitch and roll inertia
#: [kg m^2]; the centre of mass is placed from the axle-load targets (bridgesim.vehicles.models).
VEHICLE_MODELS = {
    "car": dict(length=4.5, bodies=[dict(mass=1300.0, I_pitch=1800.0, I_roll=450.0)], axles=_CAR_AXLES),
    "van": dict(length=6.0, bodies=[dict(mass=2600.0, I_pitch=5500.0, I_roll=1200.0)], axles=_VAN_AXLES),
    "bus": dict(length=12.0, bodies=[dict(mass=12000.0, I_pitch=140e3, I_roll=25e3)], axles=_BUS_AXLES),
    "truck_loaded": dict(
        length=16.5,
        kingpin=4.7,
        axles=_TRUCK_AXLES,
        bodies=[dict(mass=6000.0, I_pitch=10e3, I_roll=3e3), dict(mass=30000.0, I_pitch=400e3, I_roll=40e3)],
    ),
    # [A] inertias: the tractor's as the loaded class's scaled by mass; the empty trailer's
    # those of a 5.5 t box (80e3, 8e3 kg m^2) scaled by mass
    "truck_unloaded": dict(
        length=16.5,
        kingpin=4.7,
        axles=_EMPTY_TRUCK_AXLES,
        tractor_cg=round(_EMPTY_TRACTOR_CG_M, 4),
        bodies=[
            dict(
                mass=_EMPTY_TRACTOR_SPRUNG_KG,
                I_pitch=10e3 * _EMPTY_TRACTOR_SPRUNG_KG / 6000.0,
                I_roll=3e3 * _EMPTY_TRACTOR_SPRUNG_KG / 6000.0,
            ),
            dict(
                mass=_EMPTY_TRAILER_SPRUNG_KG,
                I_pitch=80e3 * _EMPTY_TRAILER_SPRUNG_KG / 5500.0,
                I_roll=8e3 * _EMPTY_TRAILER_SPRUNG_KG / 5500.0,
            ),
        ],
    ),
}
#: The unloaded articulated truck's parameter set before the empty semitrailer had its own
#: suspension (laden tridem springs, 3.7 t on the tridem). Kept to reproduce earlier
#: results (scenario: ``[vehicles.overrides.truck_unloaded]`` with these values).
TRUCK_UNLOADED_BEFORE_AIR_SPRINGS = dict(
    length=16.5,
    kingpin=4.7,
    axles=_TRUCK_AXLES,
    tractor_cg=2.03,
    tridem_target_kg=3_700.0,
    bodies=[dict(mass=6000.0, I_pitch=10e3, I_roll=3e3), dict(mass=5500.0, I_pitch=80e3, I_roll=8e3)],
)
#: Ranges the vehicle models' natural frequencies are checked against [Hz]
#: (tests/test_vehicles.py). Body bounce of cars, vans, buses and the laden truck 1-2 Hz
#: [A] (the laden limit of an air-equivalent suspension is 2.0 Hz, [P] Directive 96/53/EC
#: Annex II); the empty air-sprung semitrailer 1.5-3.0 Hz [A] (above its laden 1.8 Hz by
#: the gas law, below the ~3 Hz of a leaf-sprung one, [P] TRRL RR171); wheel hop 9-13 Hz
#: for light vehicles and 8-15 Hz for heavy ones [A] (the trailer axle, 350 kg a station
#: on a 0.9 MN/m tyre, hops at 8.6 Hz).
VEHICLE_FREQUENCY_BANDS_HZ = {
    "body_bounce": (1.0, 2.0),
    "empty_semitrailer_bounce": (1.5, 3.0),
    "wheel_hop_light": (9.0, 13.0),
    "wheel_hop_heavy": (8.0, 15.0),
}
#: Measured ranges of the dynamic load coefficient (wheel-load standard deviation over the
#: static load) the models are checked against on a class B road at 50-90 km/h (heavy) and
#: 50-110 km/h (light) (tests/test_wheel_loads.py): (low, high) [-].
#: Heavy vehicles: [P] Gyenes, Mitchell & Phillips (TRL 1992), "Dynamic pavement loads and
#: tests of road-friendliness for heavy vehicle suspensions": standard deviations
#: "typically 10-30 % of static loads" for steel, rubber and air suspensions on the test
#: track and public roads; [P] TRRL RR171: 5-20 % for a leaf-sprung semitrailer; air
#: suspensions carry about half the dynamic load of steel ones ([P] OECD DIVINE 1998), so
#: the low end is half RR171's 5 % (an air or parabolic-spring axle on a smooth road) and
#: the high end Gyenes et al.'s 30 %. Light vehicles: no measured range was found; [A]
#: 0.03-0.33, the upper end the three-sigma rule of suspension design (no loss of contact
#: on an ordinary road).
#: The sources give no ISO 8608 class; a class B road (the study's, "well maintained")
#: is taken as theirs, and classes A and C follow from the linear model's scaling
#: (DLC proportional to the square root of G_d(n0): half and twice).
DLC_BANDS = {"heavy": (0.025, 0.30), "light": (0.03, 0.33)}
#: Relative standard deviation of sampled unsprung masses (uniform) [-]. Study.
UNSPRUNG_MASS_REL_SD = 0.05

# ---------------------------------------------------------------------------
# Crosswind on the vehicles (bridgesim.vehicles.vehicle_aero)
# ---------------------------------------------------------------------------
#: Aerodynamic forces on the vehicles from the relative wind (scenario key
#: ``mechanisms.vehicle_aerodynamics``). [A] off by default: the coefficient curves below
#: are assumptions, not wind-tunnel data (the published tables, e.g. Zhu, Li, Xu & Zhu
#: 2012, J. Fluids Struct. 30, 35-50, by lane on a bridge deck; Liu, Han, Cai et al. 2016,
#: JWEIA 150, 15-21, six components for several vehicles; Dorigatti et al. 2012, JWEIA
#: 107-108; Baker 1991, J. Fluids Struct. 5, could not be read here, only their
#: abstracts). Give measured curves through ``vehicles.aero_coefficients_file``.
VEHICLE_AERODYNAMICS = False
#: Per-class aerodynamic geometry and coefficient-curve parameters. [A] all, with this
#: reasoning: ``side_area_m2`` the reference area (the side elevation above the ground
#: clearance), ``height_m`` the reference length of the moments (overall height),
#: ``cp_height_m`` the height of the side force's centre of pressure above the road (the
#: middle of the side elevation), ``cp_behind_front_m`` its position along the vehicle
#: (the middle of the side elevation), ``body_shares`` the share of the loads on each
#: body (tractor cab and semitrailer by side area), ``C_S90`` the side force coefficient
#: at 90 deg yaw (a long box near the ground: 0.8-1.1 per side area; rounded shapes less),
#: ``C_L0``, ``C_L90`` the lift coefficient at 0 and 90 deg (lift grows with yaw as the flow
#: goes under and over the body). Curves: C_S = C_S90 sin(psi),
#: C_L = C_L0 + (C_L90 - C_L0) sin^2(psi), rolling moment about the road-level centreline
#: C_R = C_S cp_height / height (the side force at its centre of pressure), pitching
#: moment 0 (bridgesim.vehicles.vehicle_aero.assumed_coefficients).
_ARTICULATED_AERO = dict(
    side_area_m2=48.0,
    height_m=4.0,
    cp_height_m=2.3,
    # the shares' mean of the two bodies' centres of pressure (ARTICULATED_BODY_CP_BEHIND_FRONT_M)
    cp_behind_front_m=0.17 * 1.2 + 0.83 * 9.7,
    body_shares=(0.17, 0.83),
    C_S90=1.0,
    C_L0=0.05,
    C_L90=0.4,
)
VEHICLE_AERO = {
    "car": dict(
        side_area_m2=6.0,
        height_m=1.45,
        cp_height_m=0.75,
        cp_behind_front_m=2.3,
        body_shares=(1.0,),
        C_S90=0.55,
        C_L0=0.15,
        C_L90=0.6,
    ),
    "van": dict(
        side_area_m2=12.0,
        height_m=2.5,
        cp_height_m=1.3,
        cp_behind_front_m=3.0,
        body_shares=(1.0,),
        C_S90=0.8,
        C_L0=0.1,
        C_L90=0.5,
    ),
    "bus": dict(
        side_area_m2=33.0,
        height_m=3.2,
        cp_height_m=1.75,
        cp_behind_front_m=6.0,
        body_shares=(1.0,),
        C_S90=0.85,
        C_L0=0.05,
        C_L90=0.4,
    ),
    "truck_unloaded": _ARTICULATED_AERO,
    "truck_loaded": _ARTICULATED_AERO,
}
#: Height of the fifth wheel (the coupling of tractor and semitrailer) above the road [m]:
#: the lever of the side force the kingpin passes between the units, in the units' own
#: static roll balances (bridgesim.vehicles.vehicle_aero.unit_overturning_margins). [A]
#: 1.2, the middle of the 1.1-1.3 m of standard 4 m semitrailer combinations (no coupling
#: standard was read here).
FIFTH_WHEEL_HEIGHT_M = 1.2
#: Roll stiffness of the fifth wheel between tractor and semitrailer [N m/rad]: None, the
#: coupling rigid in roll (the semitrailer rolls with the tractor, 14 DOF); a number makes
#: the semitrailer's roll a DOF of its own joined by that spring (0: free in roll; set per
#: class as ``[vehicles.overrides.<class>] fifth_wheel_roll_stiffness``). [A] rigid: a
#: plate coupling holds the semitrailer's roll until it lifts off the plate's edge and the
#: semitrailer's frame twists, so the real coupling lies between the two bounds; no
#: stiffness was read. The critical winds unit by unit (vehicle_aero.unit_critical_wind_speeds)
#: are the free bound's.
FIFTH_WHEEL_ROLL_STIFFNESS_NM_PER_RAD = None
#: Lift of a unit's windward wheels at which a unit free in roll at the fifth wheel has
#: tipped [m] (the solver then carries the vehicle on as its static loads). [A] 0.05: the
#: road's wheel hop lifts a wheel by at most 4 mm (docs/wheel_loads.md), and a hop that
#: unloads the three tridem axles' windward wheels at once falls back; a windward wheel
#: 50 mm up, over ten times that, has the body rolling about its leeward wheels (2.9 deg on
#: a 2 m track) with the wind's moment above what its weight restores, and it is still far
#: below the empty semitrailer's static tip-over angle (about 25 deg), so the criterion
#: remains on the unsafe side of a real rollover. 0: the first instant the windward wheels
#: are all off (the static balance's limit). Per class as ``[vehicles.overrides.<class>]
#: unit_tip_lift``.
UNIT_TIP_LIFT_M = 0.05
#: Centre of pressure of each body of the articulated trucks behind the front bumper [m].
#: [A] the tractor cab's middle, the semitrailer box's middle (13.6 m box from 2.9 m).
ARTICULATED_BODY_CP_BEHIND_FRONT_M = (1.2, 9.7)
#: Yaw angles of the coefficient tables [deg]. [A] every 5 deg over 0-90 (beyond 90 the
#: curves are mirrored: a wind from behind).
VEHICLE_AERO_YAW_GRID_DEG = tuple(float(a) for a in range(0, 91, 5))
#: Factors on the vehicle loads in the windward and leeward lanes [-] (windward: the lanes
#: at negative y). [A] 1.0 and 1.0: the lane dependence on a deck is measured (Zhu et al.
#: 2012: the deck lowers the side force and raises the rolling moment, by lane) but its
#: values could not be read here.
VEHICLE_AERO_LANE_FACTORS = {"windward": 1.0, "leeward": 1.0}
#: Form of the assumed coefficient curves over the yaw angle: "sine" (C_S = C_S90 sin psi,
#: the curves above) or "plateau" (the same curves on the mapped angle 90 deg min(psi /
#: psi_p, 1): they rise steeply and reach their 90-degree values at psi_p). [A] "sine":
#: the simplest odd curve with the right ends; measured curves of high-sided vehicles are
#: reported to rise nearly linearly to 30-40 deg and then flatten (Baker's wind-tunnel
#: and full-scale work, as summarised in the abstracts reachable here; no table read), which
#: is the "plateau" form; both bound the answer (ASSUMPTION_BANDS).
VEHICLE_AERO_YAW_CURVE = "sine"
#: Yaw angle at which the "plateau" curves reach their 90-degree values [deg]. [A] 35, the
#: middle of the 30-40 deg the abstracts give.
VEHICLE_AERO_PLATEAU_YAW_DEG = 35.0
# ---------------------------------------------------------------------------
# Traffic in the deck's wind (bridgesim.traffic.traffic_aero)
# ---------------------------------------------------------------------------
#: The deck's static coefficients change with the vehicles on it (scenario key
#: ``mechanisms.traffic_deck_aerodynamics``). [A] off by default: no measured increments
#: for a box girder could be read here. Wind-tunnel studies of decks with vehicles (Li, Hu,
#: Zhang & Xu 2012, J. Southwest Jiaotong Univ. 47(2), 210-217: the vehicles' position
#: changes the deck's coefficients "notably", their speed and the yaw angle hardly; Zhu,
#: Li, Xu & Zhu 2012, J. Fluids Struct. 30, 35-50) were reachable only as abstracts.
TRAFFIC_DECK_AERODYNAMICS = False
#: Coefficient increments of the deck (per B, moment per B^2) for one unit of occupancy on
#: each side: that side's tributary length lined end to end with vehicles of the reference
#: height (bridgesim.traffic.traffic_aero.occupancy); "slopes" the increments of dC/dalpha [1/rad].
#: They are the deck's own loads (the deck on its balance, the vehicles on theirs, as the
#: wind-tunnel studies measure them): the vehicles' own side force reaches the deck through
#: the tyres (mechanisms.vehicle_aerodynamics), so it is not counted again here.
#: [A] drag, from the one quantitative rule found: EN 1991-1-4, 8.3.1, adds a 2 m band for
#: road traffic to the reference depth of the deck's drag; for this box (b = 31 m, d = 4.4 m)
#: its Fig. 8.3 (solid parapets: c = 2.4 up to b/d = 0.36, falling linearly to 1.0 at
#: b/d = 5, as digitised in the xc FE program's EC1 module) gives c d = 1.0 x 4.4 m bare and
#: 1.048 x 6.4 m = 6.71 m with traffic, an increase of 2.31 m per unit length, of which
#: vehicles of 2 m side height and side force coefficient 1.0 carry 2.0 m themselves: the
#: remainder, 0.31 m, is taken as the windward side's interference on the deck (0.010 per
#: B), the leeward side half of it (sheltered by the windward traffic and the deck's own
#: separated flow). [A] lift, moment and all slopes 0: no figure was found for their sign or
#: size on a box girder; the model carries them so measured values can be given
#: (``aero.traffic_increments_windward`` / ``_leeward``: C_D, C_L, C_M, dC_D, dC_L, dC_M).
TRAFFIC_DECK_AERO = {
    "reference_height_m": 2.0,
    "windward": (0.010, 0.0, 0.0, 0.0, 0.0, 0.0),
    "leeward": (0.005, 0.0, 0.0, 0.0, 0.0, 0.0),
}
#: Height of the road surface above the deck's reference point (the shear centre, about
#: which alpha turns) [m]: the lever arm of the vehicles' side forces in torsion. [A] about
#: half the 4.3 m depth of the box girder [S].
ROAD_ABOVE_SHEAR_CENTRE_M = 2.0
#: Tyre-road friction coefficients for the side-slip index [-]. [S] dry asphalt 0.65 (Noon
#: 1994, Engineering Analysis of Vehicular Accidents, as quoted); [A] wet 0.4.
FRICTION_COEFFICIENTS = {"dry": 0.65, "wet": 0.4}
#: The driver's seat of each class: behind the front bumper, left of the centreline (the
#: driver sits on the left in right-hand traffic), above the road [m]. [A] from the usual
#: layouts (a car's seat behind the front axle, a cab-over truck's and a bus's over or
#: ahead of the front axle, high).
DRIVER_SEAT_M = {
    "car": (1.9, 0.37, 0.9),
    "van": (1.4, 0.45, 1.3),
    "bus": (1.0, 0.6, 1.8),
    "truck_unloaded": (1.2, 0.6, 2.1),
    "truck_loaded": (1.2, 0.6, 2.1),
}
#: Peak factor of the gust on the mean wind for the critical-wind comparison [-]:
#: U_gust = U (1 + g I_u). [A] g = 3.0, a 3-sigma gust (1.3 U at I_u = 0.10).
GUST_PEAK_FACTOR = 3.0

# ---------------------------------------------------------------------------
# Road surface (bridgesim.vehicles.roughness), ISO 8608
# ---------------------------------------------------------------------------
#: Reference spatial frequency n0 [cycles/m] and waviness w [-]. ISO 8608.
ROAD_N0 = 0.1
ROAD_WAVINESS = 2.0
#: Geometric-mean displacement PSD G_d(n0) of classes A-H [m^3]. ISO 8608 (some public
#: codes wrongly use the class upper limits).
ROAD_CLASS_LEVELS = {c: 16e-6 * 4.0**k for k, c in enumerate("ABCDEFGH")}
#: Road class of the study ("well maintained"). Study.
ROAD_CLASS = "B"
#: Spatial-frequency band of the synthesis [cycles/m]. ISO 8608 (the band its classification
#: covers).
ROAD_BAND = (0.011, 2.83)
#: Profile sampling interval along x [m]. [A] Nyquist 10 cycles/m, well above the band.
ROAD_DX_M = 0.05

# ---------------------------------------------------------------------------
# Coupled solver and outputs (bridgesim.solver.coupling, bridgesim.results.tables)
# ---------------------------------------------------------------------------
#: Structural time step [s]. [A] 0.01 s: ten substeps per traffic step and about eight
#: steps per period of the fastest wheel hop (12.4 Hz).
DT_STRUCTURE_S = 0.01
#: Fewest Newmark steps per period of the fastest vehicle mode [-]. [A] 8 steps keep the
#: average-acceleration period error (2 pi / 8)^2 / 12 near 5 %.
MIN_STEPS_PER_PERIOD = 8.0
#: Relative tolerance of the fixed-point iteration of each step (contact + aerodynamics). [A]
COUPLING_TOLERANCE = 1e-10
#: Largest number of fixed-point iterations in one step before the run stops. [A]
COUPLING_MAX_ITERATIONS = 50
#: How a structural step couples the deck and the vehicles [A, numerics]: "staggered" (the
#: default since 2026-12-25) accepts every step after its first pass: the tyre forces from
#: the predicted deck motion, the deck's response to them (a loosely coupled, staggered
#: scheme, whose error per step is the second pass's correction, contraction times the
#: first pass's change). The tolerance is then not met, nor checked, except on the first
#: substep of every traffic step, which iterates to COUPLING_TOLERANCE and measures the
#: contraction (STAGGERED_MAX_CONTRACTION). "iterated", the scheme before, passes the deck's
#: and the tyres' forces back and forth until the fixed point's estimated remaining error is
#: below COUPLING_TOLERANCE (two passes a step at the default tolerance, the contraction
#: being about 5e-4). With the multi-rate deck step the staggered scheme solves the deck's
#: linear aeroelastic terms with the modes (one dense modal system a step), so its one pass
#: leaves out only the vehicles' part. docs/staggered.md shows what it does to the default
#: study's statistics (every RMS and extreme within 4e-5 of its standard error) and time.
COUPLING_SCHEME = "staggered"
#: The schemes ``solver.coupling`` allows (bridgesim.config and the solver read them here).
COUPLING_SCHEMES = ("iterated", "staggered")
#: Largest contraction of the fixed point the staggered coupling accepts [-]. [A] The
#: coupling's error per step is the contraction times the step's correction; the first
#: substep of every traffic step iterates and measures it, and a larger one stops the run
#: with its time named (use the iterated coupling there). 0.01: sixty times the largest
#: measured on Case 3 (1.6e-4 over 90 s of WT, with the scenario's mechanisms and with every
#: mechanism: the vehicles' mass next to the modes' at the step; the deck's aeroelastic
#: terms, solved with the modes, are not in it), so that the default bridge and traffic
#: pass with margin while a coupling stiff enough to make one pass a step lose a per cent
#: of each correction is refused.
STAGGERED_MAX_CONTRACTION = 0.01
#: How the deck's aerodynamic forces are stepped [A, numerics]: "substep" evaluates the
#: non-linear quasi-steady forces at every structural substep and fixed-point pass, with the
#: turbulence interpolated between its samples; "multirate" evaluates the still deck's
#: forces (turbulence on the deck held at its mean-wind twist) at the wind's own samples,
#: interpolates their modal loads between them, and adds the deck motion's part through the
#: aeroelastic stiffness and damping linearised about that mean state at every pass, the
#: turbulence's change of those derivatives and the second-order terms once a substep
#: (bridgesim.solver.kernel, docs/multirate.md). Default "multirate" since 2026-12-24: on
#: the default study every RMS and extreme of h, p and alpha at midspan and over the span
#: moved by at most 0.09 of its standard error across realisations (the lateral extremes
#: by -0.24 %), and the W step costs half the substep one's (20.9 against 41.3 us).
DECK_AERO_STEP = "multirate"
#: The steps ``solver.deck_aero_step`` allows (bridgesim.config and the solver read them here).
DECK_AERO_STEPS = ("substep", "multirate")
#: The deck's aerodynamic model in the time domain [A, numerics]: "quasi-steady" (the
#: forces of bridgesim.bridge.aero at the instantaneous relative flow) or "unsteady"
#: (self-excited forces from flutter derivatives through a rational approximation with
#: lag states, buffeting through the admittance filter; bridgesim.bridge.unsteady,
#: docs/flutter.md). The quasi-steady model stays the default: the unsteady one's numbers
#: on the default study are in docs/flutter.md, and the deck's measured derivatives are
#: not reachable here, so its built-in sets are the flat plate's (graded there).
DECK_AERO_MODEL = "quasi-steady"
#: The unsteady model's flutter derivatives by default [A]: the flat plate's scaled to the
#: deck's own static slopes, drag quasi-steady (bridgesim.bridge.flutter_derivatives.
#: scaled_flat_plate). The plain flat plate has no drag derivatives (P1 = P5 = 0), so the
#: lateral modes would lose their aerodynamic damping, and its lift and moment slopes (2 pi,
#: pi / 2) are not the box's (4.6 and 1.17 here); the scaled plate keeps the box's static
#: forces and takes only the unsteadiness (Theodorsen's C(k)) from the plate.
UNSTEADY_FLUTTER_DERIVATIVES = "scaled-flat-plate"
#: Lags of the rational approximation of the flutter derivatives in the time domain [A,
#: numerics]: three fit the flat plate's forces within 0.05 % of their largest value over
#: the default bridge's reduced frequencies at 10-40 m/s (two: 0.03-0.3 %); more lags add
#: states without a visible gain.
UNSTEADY_RATIONAL_LAGS = 3
#: States of the admittance filter [A, numerics]: five fit Liepmann's |chi|^2 within
#: 1.2 % over K = B omega / U = 0.01-20 (four: 3.1 %; three: 8 % and six: 6 %, both
#: refused, as any fit beyond 5 %; bridgesim.bridge.admittance).
UNSTEADY_ADMITTANCE_STATES = 5
#: Largest error of the flutter derivatives' rational fit a run accepts [A, numerics], as a
#: fraction of the largest force of each pair over the fitted band: 2 % moves a mode's
#: aerodynamic damping by a few per cent of itself at most, within the 5 % the time domain
#: is held to against the eigenvalue analysis (tests/test_unsteady.py).
UNSTEADY_FIT_TOLERANCE = 0.02
#: Structural run-up before t = 0 (not written) [s]. [A] several decay times of the
#: aerodynamically damped vertical modes (1 / (zeta omega) ~ 25 s at 20 m/s).
RUN_UP_S = 60.0

#: How the bridge starts each realisation [A, reasoned]: "stationary" draws the modal state
#: (q, q') from the stationary covariance of the linearised buffeting response at the
#: realisation's mean wind (bridgesim.bridge.buffeting), so the record does not begin with a
#: response that is still building up: the first lateral mode decays with a time constant
#: of about 325 s (0.5 % structural damping plus aerodynamic), against the 60 s run-up.
#: "static" (at rest in static equilibrium) is the start before it.
BRIDGE_START = "stationary"
#: Output interval of modal and station histories [s]. [A]
OUTPUT_DT_S = 0.1
#: Output interval of per-vehicle rows [s]. [A] keeps the vehicles table near 20 MB / run.
VEHICLE_OUTPUT_DT_S = 0.5
#: Spacing of the output stations along the deck [m]. [A] 27 intervals, plus the key points
#: (KEY_POINTS_X_M) that do not fall on them.
OUTPUT_STATION_SPACING_M = 100.0
#: Spacing of the envelope grid along the deck [m]. [A]
ENVELOPE_SPACING_M = 10.0
#: Modal displacement above which a run counts as diverged [m]. [A] 50 m at a deck point
#: is far beyond any physical response.
DIVERGENCE_DISPLACEMENT_M = 50.0
#: Realisations per case and recorded duration of each. Study.
REALISATIONS_PER_CASE = 6
RECORDED_DURATION_S = 600.0


def kmh_to_ms(speed_kmh: float) -> float:
    """Convert a speed from km/h to m/s.

    Parameters
    ----------
    speed_kmh : float
        Speed [km/h].

    Returns
    -------
    float
        Speed [m/s].

    Examples
    --------
    >>> kmh_to_ms(90.0)
    25.0
    """
    return speed_kmh / 3.6


__all__ = [name for name in dir() if name.isupper()] + ["air_spring_rate", "kmh_to_ms"]
# ---------------------------------------------------------------------------
# Bands of the assumed inputs the WT / (W+T) answer rests on (bridgesim.studies.bounds)
# ---------------------------------------------------------------------------
#: For each assumed input that the attribution's terms depend on: the scenario key that
#: moves it, its value at the low and the high end of the band, the runs it can change
#: where fewer than its section's (``runs``), and the reasoning; grade
#: [A] for every band (no source gives the inputs; the bands are argued, not measured).
#: ``bridgesim bounds`` runs every end on the attribution's last configuration (every
#: mechanism on) and tells which conclusions hold over all of them.
ASSUMPTION_BANDS = {
    "vehicle_side_force": dict(
        runs=("WT",),  # in still air (T) a vehicle meets zero yaw: C_S, C_R vanish, both forms agree
        key="vehicles.aero_side_force_scale",
        low=0.7,
        high=1.3,
        reasoning="C_S90 of box-like road vehicles near the ground lies about 0.8-1.1 per side area in the "
        "reachable summaries and rounded shapes lower; the assumed values (trucks 1.0, buses 0.85, cars 0.55) "
        "times 0.7-1.3 cover that range for every class",
    ),
    "vehicle_lift": dict(
        key="vehicles.aero_lift_scale",
        low=0.0,
        high=2.0,
        reasoning="no lift coefficient of a road vehicle in a crosswind could be read; from none to twice the "
        "assumed 0.05-0.6",
    ),
    "vehicle_rolling_moment": dict(
        runs=("WT",),  # in still air (T) a vehicle meets zero yaw: C_S, C_R vanish, both forms agree
        key="vehicles.aero_rolling_moment_scale",
        low=0.7,
        high=1.5,
        reasoning="C_R = C_S cp_height / height puts the side force at the middle of the side elevation; on a "
        "deck the rolling moment is reported higher than on the ground (Zhu, Li, Xu & Zhu 2012, abstract), "
        "so up to +50 %; a lower centre of pressure -30 %",
    ),
    "vehicle_yaw_curve": dict(
        runs=("WT",),  # in still air (T) a vehicle meets zero yaw: C_S, C_R vanish, both forms agree
        key="vehicles.aero_yaw_curve",
        low="sine",
        high="plateau",
        reasoning="C_S = C_S90 sin(psi) against curves that rise nearly linearly to 30-40 deg and flatten "
        "(VEHICLE_AERO_YAW_CURVE; plateau at VEHICLE_AERO_PLATEAU_YAW_DEG): at the yaw angles of moving "
        "vehicles (34-49 deg at 80 km/h in a 15-25 m/s crosswind) the plateau form carries 1.3-1.8 times the "
        "side force",
    ),
    "leeward_lane_factor": dict(
        key="vehicles.aero_lane_factor_leeward",
        low=0.5,
        high=1.0,
        reasoning="the windward traffic and the deck's edge shelter the leeward lanes (the lane dependence on "
        "a deck is measured, Zhu et al. 2012, its values not read): from half the load to none sheltered",
    ),
    "deck_increments": dict(
        key="mechanisms.traffic_deck_aero_scale",
        low=0.0,
        high=3.0,
        reasoning="the deck's drag increments with traffic calibrated to the EN 1991-1-4 traffic band (1); "
        "0 the bare deck; 3 three times that (the lift and moment increments are assumed 0 throughout)",
    ),
    "pylon_vertical_bearing": dict(
        key="bridge.pylon_vertical_bearing",
        low=False,
        high=True,
        reasoning="the deck free vertically and in torsion at the pylons (the sources describe it continuous "
        "between the anchor blocks) against bearings there: first antisymmetric torsional mode 0.336 or "
        "0.408 Hz",
    ),
    "pylon_longitudinal_stiffness": dict(
        key="bridge.pylon_longitudinal_stiffness_n_per_m",
        low=0.5 * PYLON_LONGITUDINAL_STIFFNESS_N_PER_M,
        high=2.0 * PYLON_LONGITUDINAL_STIFFNESS_N_PER_M,
        reasoning="a cantilever estimate from an assumed leg section (PYLON_LONGITUDINAL_STIFFNESS_N_PER_M); "
        "a factor of 2 either way on its second moment of area; the model is recalibrated at each end",
    ),
}
#: Bands of the inputs the vehicle-safety tail counts hang on (bridgesim.studies.bounds with
#: ``kind="safety"``; ``bridgesim bounds --safety``). A wheel of an empty truck leaves the
#: road when its tyre force falls 1 / DLC standard deviations below its mean (about 3.8 on
#: the default class B road), so the share of crossings with a lift-off is a tail count: it
#: moves by a large factor with a small change of the road or of the axle. Each band reruns
#: the T and WT runs; a key ``vehicles.overrides.<class>.axles.<field>`` is a factor on that
#: field of every axle of the class (1 the parameter set as it is).
SAFETY_BANDS = {
    "road_roughness": dict(
        key="road.roughness_level_m3",
        low=ROAD_CLASS_LEVELS["A"] * 2.0,
        high=ROAD_CLASS_LEVELS["B"] * 2.0,
        reasoning="ISO 8608 class B spans G_d(n0) = 32-128e-6 m^3 between its boundaries with A and C; the "
        "study takes its geometric mean, 64e-6 (ROAD_CLASS). A new deck surfacing is nearer A, a worn one nearer "
        "C: the band is the class's own width (the wheel forces' standard deviation x0.71-1.41)",
    ),
    "empty_truck_axle_loads": dict(
        key="vehicles.overrides.truck_unloaded.tridem_target_kg",
        low=5_500.0,
        high=4_250.0,
        reasoning="the empty semitrailer's kingpin load decides the empty tractor's drive-axle load (3.2 t with "
        "the weighed example's 1.25 t on the kingpin, EMPTY_SEMITRAILER_TARE_KG): 0.9-2.15 t on the kingpin "
        "puts 2.9-4.0 t on the drive axle (a body with its load space further forward, or a heavier front "
        "wall and landing gear) [A]",
    ),
    "empty_truck_unsprung_mass": dict(
        key="vehicles.overrides.truck_unloaded.axles.m_u",
        low=0.8,
        high=1.2,
        reasoning="unsprung masses from axle catalogues and an assumed half-sprung share of springs and arms "
        "(TRAILER_UNSPRUNG_PER_STATION_KG): +-20 % on every axle of the empty truck covers aluminium "
        "against steel wheels, disc against drum brakes and the sprung share; the sprung masses stay",
    ),
    "empty_truck_tyre_stiffness": dict(
        key="vehicles.overrides.truck_unloaded.axles.k_t",
        low=0.85,
        high=1.15,
        reasoning="a truck tyre's vertical rate grows about in proportion to its inflation pressure (7.5-9 bar "
        "in service) and differs between sizes (315/80 R22.5 against 385/65 R22.5 on the trailer): +-15 % "
        "on every axle of the empty truck [A]",
    ),
    "empty_truck_fifth_wheel": dict(
        key="vehicles.overrides.truck_unloaded.fifth_wheel_roll_stiffness",
        low=0.0,
        high=None,
        reasoning="the coupling between its bounds (FIFTH_WHEEL_ROLL_STIFFNESS_NM_PER_RAD): free in roll, each "
        "unit on its own axles (a semitrailer tips alone when its windward wheels are all off), against rigid, "
        "the default (the tractor holds the semitrailer's roll)",
    ),
}


# ---------------------------------------------------------------------------
# Fatigue (bridgesim.bridge.details, bridgesim.bridge.fatigue, bridgesim.analysis.fatigue)
# ---------------------------------------------------------------------------
#: Young's modulus of the box girder's structural steel [Pa]. [P] EN 1993-1-1, 3.2.6.
DECK_STEEL_MODULUS_PA = 210e9
#: Depth of the box girder [m]. [S] 4.36 m (the deck is 4.3-4.4 m deep in every source read).
DECK_DEPTH_M = 4.36
#: Height of the girder's centroid above its bottom plate [m]. [A] the orthotropic top
#: plate (12-14 mm with troughs) is heavier than the bottom (10-12 mm with troughs), which
#: puts the centroid a little above mid-depth's 2.18 m: 2.2 m, band 1.9-2.5 m. A bottom
#: fibre's stress scales with it.
DECK_CENTROID_ABOVE_BOTTOM_M = 2.2
#: Area enclosed by the box's wall mid-line [m^2], for Bredt's shear flow. [A] the 31 m
#: by 4.36 m outline less the inclined webs' corners: about 0.75 of the rectangle, 100 m^2.
DECK_ENCLOSED_AREA_M2 = 100.0
#: Thickness of the box's web (inclined side plate) [m]. [A] 12 mm, a usual web plate of
#: an orthotropic box of this size (no drawing was read); the shear stress is inverse to it.
DECK_WEB_THICKNESS_M = 0.012

#: S-N curves by name (bridgesim.bridge.fatigue.SNCurve's fields; category in MPa).
#: EN 1993-1-9:2005 Fig. 7.1 (direct stress: m1 = 3 to N_D = 5e6, m2 = 5 to the cut-off
#: at 1e8) and Fig. 7.2 (shear: m = 5 straight to 1e8); EN 1993-1-11:2006 Table 9.1 for
#: tension components (a single slope m = 4), its text not reachable here: the categories
#: are as the standard is widely quoted, graded [A] until checked against it.
SN_CURVES = {
    "EN1993-1-9 71": dict(
        category_mpa=71.0,
        m1=3.0,
        m2=5.0,
        knee_cycles=5e6,
        cutoff_cycles=1e8,
        source="[P] EN 1993-1-9 Fig. 7.1, category 71: transverse butt welds made from one side on a backing "
        "strip (Table 8.3), the bottom plate's site splices of an orthotropic box [A] the detail assumed",
    ),
    "EN1993-1-9 shear 100": dict(
        category_mpa=100.0,
        m1=5.0,
        m2=5.0,
        knee_cycles=1e8,
        cutoff_cycles=1e8,
        source="[P] EN 1993-1-9 Fig. 7.2 and Table 8.1 detail 6-7, base material in shear (Delta tau_C = 100 "
        "MPa, m = 5) [A] the web's plate away from welds",
    ),
    "EN1993-1-11 locked coil 150": dict(
        category_mpa=150.0,
        m1=4.0,
        m2=4.0,
        knee_cycles=1e8,
        cutoff_cycles=1e8,
        source="[A] EN 1993-1-11 Table 9.1 as quoted: fully locked coil ropes with metallic or resin sockets, "
        "Delta sigma_C = 150 MPa, m = 4 (the text not read here; band 112-160 MPa over the rope and socket "
        "groups); the Great Belt's hangers are locked-coil ropes in resin (Wirelock) sockets [S]",
    ),
    "EN1993-1-11 parallel wire 160": dict(
        category_mpa=160.0,
        m1=4.0,
        m2=4.0,
        knee_cycles=1e8,
        cutoff_cycles=1e8,
        source="[A] EN 1993-1-11 Table 9.1 as quoted: bundles of parallel wires, Delta sigma_C = 160 MPa, m = 4; "
        "an air-spun main cable is outside the standard's scope (its note), so this is a reference, not a rule",
    ),
}

_MIDSPAN = SPANS_M[0] + SPANS_M[1] / 2
_QUARTER = SPANS_M[0] + SPANS_M[1] / 4
#: A hanger position one hanger spacing from the west pylon [m].
_NEAR_PYLON = SPANS_M[0] + DECK_LENGTH_M / 110.0
#: The named details whose stress histories are recovered (bridgesim.bridge.details.Detail's
#: fields). Positions [A] where each kind is known to be critical: the shortest hangers at
#: midspan (their stiffness takes the largest share of a local load), a quarter-span
#: hanger, a hanger one spacing from the pylon (the longest main-span ones, whose clamps
#: see the cable's largest slope), the main cable at midspan, the girder's bottom plate at
#: midspan and at the quarter point, its windward nose (lateral bending) at midspan, and a
#: web in shear next to the pylon (the largest torque). All on the windward (eastbound,
#: y < 0) side, where the heavier trucks of the slow lane drive.
FATIGUE_DETAILS = {
    "hanger_midspan": dict(
        kind="hanger", x_m=_MIDSPAN, side="windward", area_m2=HANGER_AREA_M2, sn_curve="EN1993-1-11 locked coil 150"
    ),
    "hanger_quarter": dict(
        kind="hanger", x_m=_QUARTER, side="windward", area_m2=HANGER_AREA_M2, sn_curve="EN1993-1-11 locked coil 150"
    ),
    "hanger_near_pylon": dict(
        kind="hanger", x_m=_NEAR_PYLON, side="windward", area_m2=HANGER_AREA_M2, sn_curve="EN1993-1-11 locked coil 150"
    ),
    "cable_midspan": dict(
        kind="cable", x_m=_MIDSPAN, side="windward", area_m2=CABLE_AREA_M2, sn_curve="EN1993-1-11 parallel wire 160"
    ),
    "bottom_plate_midspan": dict(
        kind="deck_normal",
        x_m=_MIDSPAN,
        y_m=0.0,
        z_m=-DECK_CENTROID_ABOVE_BOTTOM_M,
        modulus_pa=DECK_STEEL_MODULUS_PA,
        sn_curve="EN1993-1-9 71",
    ),
    "bottom_plate_quarter": dict(
        kind="deck_normal",
        x_m=_QUARTER,
        y_m=0.0,
        z_m=-DECK_CENTROID_ABOVE_BOTTOM_M,
        modulus_pa=DECK_STEEL_MODULUS_PA,
        sn_curve="EN1993-1-9 71",
    ),
    "nose_midspan": dict(
        kind="deck_normal",
        x_m=_MIDSPAN,
        y_m=-DECK_WIDTH_M / 2,
        z_m=0.0,
        modulus_pa=DECK_STEEL_MODULUS_PA,
        sn_curve="EN1993-1-9 71",
    ),
    "web_shear_near_pylon": dict(
        kind="deck_shear",
        x_m=_NEAR_PYLON,
        enclosed_area_m2=DECK_ENCLOSED_AREA_M2,
        wall_m=DECK_WEB_THICKNESS_M,
        sn_curve="EN1993-1-9 shear 100",
    ),
}

#: The site's wind climate at deck height: Weibull scale [m/s] and shape [-] of the
#: 10-minute mean speed. [A] no record of the Sprogø mast's distribution was reached; a
#: Danish inner-water site at 60-70 m has a mean of 8-9.5 m/s and a shape of 2.0-2.3
#: (wind-atlas figures for open water at that height): A = 9.5 m/s, k = 2.2, band
#: A 8.5-10.5 m/s, k 1.9-2.5. A check against the extremes: Sprogø's 50-year basic wind of
#: 22 +- 1 m/s at 10 m (Kristensen, Rathmann & Hansen 1999, "Extreme winds in Denmark",
#: Risø-R-1068 [S]) is about 30 m/s at 70 m over water, a speed this Weibull puts above
#: 3.5e-6 of the 10-minute means (about 2 minutes a year): the parent distribution is not
#: made to hold the extremes, and fatigue needs its body, not its tail.
WIND_WEIBULL_SCALE_MS = 9.5
WIND_WEIBULL_SHAPE = 2.2
#: Share of the year the wind blows across the deck (within +-45 deg of its normal) [-].
#: [A] 0.4: directions spread evenly would give 0.5, and the prevailing westerlies blow
#: along the east-west bridge ([S] Sund & Baelt via Wirelock: "the predominant wind
#: direction in Denmark is from the west"); band 0.3-0.5. The rest of the year counts as
#: still air for the deck (its traffic alone), which leaves out the along-span wind's
#: smaller buffeting.
CROSSWIND_SHARE = 0.4
#: Design life of the bridge, for the lifetime damage [years]. [P] EN 1990 Table 2.1,
#: category 5 (monumental buildings, bridges): 100 years.
DESIGN_LIFE_YEARS = 100.0
#: The fatigue answer's assumed inputs, each with the ends of its band and the reasoning
#: (bridgesim.analysis.fatigue.fatigue_bands). ``curve``: a field of a named S-N curve;
#: ``range``: a factor on the listed details' stress ranges (each is linear in the
#: property); ``climate``: a field of the fatigue section's climate.
FATIGUE_BANDS = {
    "hanger_category": dict(
        kind="curve",
        target="EN1993-1-11 locked coil 150",
        field="category_mpa",
        low=112.0,
        high=160.0,
        reasoning="the tension-component categories of EN 1993-1-11 as quoted span 112 (ropes in sockets of "
        "lesser groups) to 160 MPa (parallel wires); the standard's table was not read here [A]",
    ),
    "deck_category": dict(
        kind="curve",
        target="EN1993-1-9 71",
        field="category_mpa",
        low=63.0,
        high=80.0,
        reasoning="one EN 1993-1-9 class either side of 71: the bottom plate's splice detail is not known (a "
        "butt weld on a backing strip 71, a trough splice 63, a ground flush weld 80 and up) [A]",
    ),
    "tension_slope": dict(
        kind="curve",
        target="EN1993-1-11 locked coil 150",
        field="m1",
        low=3.0,
        high=5.0,
        reasoning="the tension components' single slope m = 4 against the steel details' 3 and 5: how much "
        "of the combined-over-separate ratio is the slope (damage grows with the range to the power m) [A]",
    ),
    "centroid_height": dict(
        kind="range",
        target=("bottom_plate_midspan", "bottom_plate_quarter"),
        low=1.9 / DECK_CENTROID_ABOVE_BOTTOM_M,
        high=2.5 / DECK_CENTROID_ABOVE_BOTTOM_M,
        reasoning="the girder's centroid 1.9-2.5 m above its bottom plate (DECK_CENTROID_ABOVE_BOTTOM_M): a "
        "bottom fibre's stress is proportional to it [A]",
    ),
    "hanger_area": dict(
        kind="range",
        target=("hanger_midspan", "hanger_quarter", "hanger_near_pylon"),
        low=(0.075 / 0.098) ** 2,
        high=(0.075 / 0.065) ** 2,
        reasoning="the hanger sizes of the bridge, 65 to 98 mm locked-coil ropes [S] (Wirelock), against the "
        "75 mm assumed: the stress is inverse to the area at the same stiffness share (the model's hanger "
        "stiffness stays; a stiffer hanger would also draw more load, which this band leaves out) [A]",
    ),
    "web_thickness": dict(
        kind="range",
        target=("web_shear_near_pylon",),
        low=DECK_WEB_THICKNESS_M / 0.014,
        high=DECK_WEB_THICKNESS_M / 0.010,
        reasoning="webs of 10-14 mm (DECK_WEB_THICKNESS_M): Bredt's shear is inverse to the wall [A]",
    ),
    "weibull_scale": dict(
        kind="climate",
        field="weibull_scale_ms",
        low=8.5,
        high=10.5,
        reasoning="the 10-minute mean's Weibull scale at deck height, 8.5-10.5 m/s (WIND_WEIBULL_SCALE_MS) [A]",
    ),
    "weibull_shape": dict(
        kind="climate",
        field="weibull_shape",
        low=1.9,
        high=2.5,
        reasoning="its shape, 1.9-2.5 (WIND_WEIBULL_SHAPE) [A]",
    ),
    "crosswind_share": dict(
        kind="climate",
        field="crosswind_share",
        low=0.3,
        high=0.5,
        reasoning="the share of the year the wind blows across the deck, 0.3-0.5 (CROSSWIND_SHARE) [A]",
    ),
}
