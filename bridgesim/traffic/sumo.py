"""Microscopic traffic on the deck: SUMO network, demand, and a libsumo session.

The road is one carriageway per direction, each in three SUMO edges: approach (1.6 km),
bridge window (the 2694 m deck plus 200 m each side) and exit (300 m, ``parameters.EXIT_LENGTH_M``). Network
coordinates are deck coordinates (netconvert keeps them with
``--offset.disable-normalization``): x is measured from the west anchorage for both
directions, so a vehicle's front-bumper x is read directly from ``vehicle.getPosition``.

Every step :meth:`TrafficSession.step` returns a :class:`TrafficFrame`, a struct of numpy
arrays with the vehicles any part of which lies within the deck plus the entry margin.
Vehicles whose front has left the deck while their rear is still on it are included
because the window edge extends past the anchorages.

Access pattern (measured with libsumo 1.28, ``benchmarks/bench_traffic.py``): with libsumo in
process, ``edge.getLastStepVehicleIDs`` plus plain getters beat variable and context
subscriptions, so that is what :meth:`TrafficSession.step` uses.
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import parameters as P
from ..cache import check_locations, digest, scratch_dir, source_digest, user_cache_dir, writable
from ..config import Scenario, ScenarioError, TrafficConfig
from ..seeds import SeedStreams, seed_streams
from .frames import TrafficFrame

#: Folder with the plain-XML network sources: package data, so a wheel carries them. The
#: built network goes to the user cache (:func:`network_dir`), never beside the sources,
#: which may sit in a read-only site-packages.
SUMO_NET_DIR = Path(__file__).resolve().parent / "sumo_net"
NETWORK_SOURCES = ("greatbelt.nod.xml", "greatbelt.edg.xml", "greatbelt.typ.xml")
#: Edge sequence of each direction; index 0 eastbound (+x), 1 westbound (-x).
ROUTES = (
    ("east_approach", "east_bridge", "east_exit"),
    ("west_approach", "west_bridge", "west_exit"),
)
BRIDGE_EDGES = (ROUTES[0][1], ROUTES[1][1])
#: netconvert options: keep input coordinates (deck x), no U-turns, and 4 decimals so
#: that lane centres at -5.625 / -1.875 m are not rounded to the default 2.
NETCONVERT_OPTIONS = (
    "--offset.disable-normalization",
    "true",
    "--no-turnarounds",
    "true",
    "--precision",
    "4",
)
DIRECTION_SIGN = np.array([1.0, -1.0])
#: Network y of the lane centres is the deck y shifted by half the median towards the
#: centreline (netconvert lays each carriageway's lanes against the centreline).
_NET_TO_DECK_Y = np.array([-P.MEDIAN_WIDTH_M / 2, +P.MEDIAN_WIDTH_M / 2])

CLASS_LENGTH_M = np.array([P.VEHICLE_TYPES[c]["length"] for c in P.VEHICLE_CLASSES])


def _sumo_binary(name: str) -> str:
    import sumolib  # ships with eclipse-sumo

    return sumolib.checkBinary(name)


def import_libsumo():
    """Import libsumo without its Arrow version notice.

    The SUMO wheels carry a private, renamed copy of Arrow for SUMO's own Parquet output;
    libsumo's ``__init__`` prints a notice when the installed pyarrow's version differs.
    bridgesim pins pyarrow to the same minor release (pyproject.toml), so the notice does
    not appear; should a user's environment differ anyway, exactly that two-line notice is
    captured here and anything else libsumo prints is passed through.
    """
    if "libsumo" in sys.modules:
        return sys.modules["libsumo"]
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        import libsumo
    kept = [
        line
        for line in buffer.getvalue().splitlines()
        if not (
            line.startswith("Warning! pyarrow is installed with version")
            or line.startswith(" Try to uninstall pyarrow or install a matching pyarrow")
        )
    ]
    if kept:
        print("\n".join(kept))
    return libsumo


# ---------------------------------------------------------------------------
# Network build
# ---------------------------------------------------------------------------
def _sources_digest(source_dir: Path, options=NETCONVERT_OPTIONS) -> str:
    import sumolib

    return digest(
        source_digest(source_dir / name for name in NETWORK_SOURCES),
        str(getattr(sumolib, "__version__", "")),
        *options,
    )


def network_sources_digest() -> str:
    """Digest of what the default network is built from: its sources in ``sumo_net/``,
    sumolib's version and netconvert's options (what a recording of its traffic depends on
    beside the code)."""
    return _sources_digest(SUMO_NET_DIR)


@dataclass(frozen=True)
class RoadLayout:
    """The network's edges: the default one, or with the bridge edges split for closures.

    A lane can be closed in SUMO only on a whole edge, and the bridge window is one edge
    per direction, so a lane closure over a stretch splits both directions' bridge edges at
    its ends (``splits_m``, x from the west anchorage [m]). The first window edge of each
    direction in its driving order keeps the default name (``east_bridge``, ``west_bridge``),
    the following ones get ``.1``, ``.2``, .... Split networks are built without internal
    junction lanes (``--no-internal-links``): a vehicle passes from one window edge to the
    next with nothing between, so it never drops out of the edges the frames read. With no
    splits this is the default network, built as before.
    """

    splits_m: tuple = ()

    @classmethod
    def for_closures(cls, closures) -> RoadLayout:
        """The layout whose edges begin and end at every closure's ends."""
        return cls(tuple(sorted({float(c.x_start_m) for c in closures} | {float(c.x_end_m) for c in closures})))

    @property
    def window_bounds_m(self) -> tuple:
        """x of the window's nodes, west to east [m]: the window's ends and the splits."""
        return (_BRIDGE_EDGE_START_X[0], *self.splits_m, _BRIDGE_EDGE_START_X[1])

    def bridge_edges(self, direction: int) -> tuple:
        """The window's edges of ``direction`` (0 eastbound, 1 westbound) in driving order."""
        base = ROUTES[direction][1]
        return tuple(base if k == 0 else f"{base}.{k}" for k in range(len(self.splits_m) + 1))

    @functools.cached_property
    def routes(self) -> tuple:
        """Each direction's edges: approach, the window's edges, exit (made once: the session
        reads them every step)."""
        return tuple((r[0], *self.bridge_edges(d), r[2]) for d, r in enumerate(ROUTES))

    @functools.cached_property
    def all_bridge_edges(self) -> tuple:
        """Every window edge, eastbound first (made once: the frames read them every step)."""
        return self.bridge_edges(0) + self.bridge_edges(1)

    def edge_at(self, direction: int, x: float) -> tuple:
        """(index into ``bridge_edges(direction)``, lane position along that edge [m]) of x."""
        bounds = self.window_bounds_m
        if direction == 0:
            k = int(np.clip(np.searchsorted(bounds, x, side="right") - 1, 0, len(bounds) - 2))
            return k, float(x - bounds[k])
        east_to_west = bounds[::-1]
        k = int(np.clip(np.searchsorted(-np.asarray(east_to_west), -x, side="right") - 1, 0, len(bounds) - 2))
        return k, float(east_to_west[k] - x)

    def edges_within(self, direction: int, x0: float, x1: float) -> tuple:
        """The window's edges of ``direction`` lying inside [x0, x1] [m]."""
        bounds = self.window_bounds_m
        inside = [k for k in range(len(bounds) - 1) if bounds[k] >= x0 - 1e-9 and bounds[k + 1] <= x1 + 1e-9]
        n = len(bounds) - 1
        edges = self.bridge_edges(direction)
        return tuple(edges[k] if direction == 0 else edges[n - 1 - k] for k in inside)

    def write_sources(self, out_dir: Path) -> Path:
        """The plain-XML sources of this layout (the package's, with the splits) in ``out_dir``
        (each file written under a temporary name and renamed: concurrent runs may write the
        same folder)."""
        out_dir.mkdir(parents=True, exist_ok=True)

        def write(tree_or_bytes, name):
            fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=f".{name}.")
            with os.fdopen(fd, "wb") as f:
                if isinstance(tree_or_bytes, bytes):
                    f.write(tree_or_bytes)
                else:
                    tree_or_bytes.write(f, encoding="UTF-8", xml_declaration=True)
            os.chmod(tmp, 0o644)  # mkstemp's 0600 would hide the cache from other users
            os.replace(tmp, out_dir / name)

        nodes = ET.parse(SUMO_NET_DIR / "greatbelt.nod.xml")
        for k, x in enumerate(self.splits_m, 1):
            ET.SubElement(nodes.getroot(), "node", id=f"window_split{k}", x=f"{x:.4f}", y="0.0", type="priority")
        write(nodes, "greatbelt.nod.xml")
        edges = ET.parse(SUMO_NET_DIR / "greatbelt.edg.xml")
        root = edges.getroot()
        names = ["west_window", *(f"window_split{k}" for k in range(1, len(self.splits_m) + 1)), "east_window"]
        for direction in (0, 1):
            old = root.find(f"edge[@id='{ROUTES[direction][1]}']")
            at = list(root).index(old)
            root.remove(old)
            chain = names if direction == 0 else names[::-1]
            for k, edge in enumerate(self.bridge_edges(direction)):
                e = ET.Element("edge", dict(old.attrib))  # every attribute of the edge it replaces
                e.set("id", edge)
                e.set("from", chain[k])
                e.set("to", chain[k + 1])
                root.insert(at + k, e)
        write(edges, "greatbelt.edg.xml")
        write((SUMO_NET_DIR / "greatbelt.typ.xml").read_bytes(), "greatbelt.typ.xml")
        return out_dir


#: the default network: no splits
DEFAULT_LAYOUT = RoadLayout()


def network_dir(source_dir: Path | None = None) -> Path:
    """Where :func:`build_network` puts the network by default: the user cache folder
    ``sumo-net-<digest>`` (:func:`bridgesim.cache.user_cache_dir`), named by the sources'
    digest, so changed sources or another SUMO version build afresh beside the old build."""
    return _network_folder(_sources_digest(Path(source_dir or SUMO_NET_DIR)))


def _network_folder(sources_digest: str) -> Path:
    return user_cache_dir("sumo-net-" + sources_digest[:16])


def build_network(
    source_dir: Path | None = None,
    out_dir: Path | None = None,
    force: bool = False,
    layout: RoadLayout = DEFAULT_LAYOUT,
) -> Path:
    """Build ``greatbelt.net.xml`` with netconvert when it is missing or stale.

    By default into :func:`network_dir` (the user cache, never the package folder); when
    that cache is read-only, a network it lacks is built in this process's scratch folder
    (:func:`bridgesim.cache.scratch_dir`, removed at exit).
    Staleness is judged by a digest (:mod:`bridgesim.cache`) of the sources, the SUMO
    version and the netconvert options, stored beside the network. netconvert's
    timestamped header comment is stripped so that two builds of the same sources are
    byte-identical. The file is written under a temporary name
    and renamed, so concurrent builders never see half a network.

    A ``layout`` with splits (lane closures, :class:`RoadLayout`) builds from the package's
    sources with the window edges split, written to a cache folder of their own, without
    internal junction lanes.

    Returns
    -------
    Path of the network file.
    """
    if out_dir is None:
        check_locations()  # XDG_CACHE_HOME named if its folder cannot be used
    options = NETCONVERT_OPTIONS
    if layout.splits_m:
        options = NETCONVERT_OPTIONS + ("--no-internal-links", "true")
        key = digest(_sources_digest(SUMO_NET_DIR), *map(repr, layout.splits_m))[:16]
        src_dir = user_cache_dir("sumo-net-src-" + key)
        # a read-only cache is never written: the sources (and the network their digest
        # names, if the cache lacks it) go to this process's scratch folder
        source_dir = layout.write_sources(src_dir if writable(src_dir) else scratch_dir() / src_dir.name)
    source_dir = Path(source_dir or SUMO_NET_DIR)
    digest_now = _sources_digest(source_dir, options)
    default_out = out_dir is None
    out_dir = Path(out_dir or _network_folder(digest_now))

    def fresh(folder):
        net, stamp = folder / "greatbelt.net.xml", folder / "greatbelt.net.sha256"
        return not force and net.is_file() and stamp.is_file() and stamp.read_text().strip() == digest_now

    if fresh(out_dir):
        return out_dir / "greatbelt.net.xml"
    if default_out and not writable(out_dir):
        out_dir = scratch_dir() / out_dir.name
    out_dir.mkdir(parents=True, exist_ok=True)
    net = out_dir / "greatbelt.net.xml"
    stamp = out_dir / "greatbelt.net.sha256"
    if fresh(out_dir):
        return net
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        raw = Path(tmp) / "raw.net.xml"
        cmd = [
            _sumo_binary("netconvert"),
            "--node-files",
            str(source_dir / "greatbelt.nod.xml"),
            "--edge-files",
            str(source_dir / "greatbelt.edg.xml"),
            "--type-files",
            str(source_dir / "greatbelt.typ.xml"),
            *options,
            "--output-file",
            str(raw),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"netconvert failed ({proc.returncode}):\n{proc.stderr}")
        text = raw.read_text()
        start = text.find("<!-- generated on")
        if start >= 0:
            end = text.find("-->", start)
            text = text[:start] + text[end + 3 :].lstrip("\n")
        final = Path(tmp) / "final.net.xml"
        final.write_text(text)
        os.replace(final, net)
    stamp.write_text(digest_now + "\n")
    return net


# ---------------------------------------------------------------------------
# Vehicle types and demand
# ---------------------------------------------------------------------------
def vtypes_xml(traffic: TrafficConfig, vehicle_types: dict | None = None) -> str:
    """SUMO additional file with one vType per class, Wiedemann car following for all.

    Parameters
    ----------
    traffic : TrafficConfig
        Its Wiedemann ``security`` and ``estimation`` [-] are used.
    vehicle_types : dict, optional
        Class name -> type data in the layout of ``parameters.VEHICLE_TYPES`` (length [m],
        max_speed_kmh [km/h], accel, decel, emergency_decel [m/s^2], vclass,
        speed_factor); default ``parameters.VEHICLE_TYPES``
        (a scenario's: ``scenario.vehicles.sumo_types()``).

    Returns
    -------
    str
        The XML text.
    """
    types = P.VEHICLE_TYPES if vehicle_types is None else vehicle_types
    root = ET.Element("additional")
    for name in P.VEHICLE_CLASSES:
        t = types[name]
        mean, sd, lo, hi = t["speed_factor"]
        ET.SubElement(
            root,
            "vType",
            {
                "id": name,
                "vClass": t["vclass"],
                "length": f"{t['length']}",
                "minGap": f"{P.WIEDEMANN['minGap']}",
                "maxSpeed": f"{P.kmh_to_ms(t['max_speed_kmh']):.6f}",
                "accel": f"{t['accel']}",
                "decel": f"{t['decel']}",
                "emergencyDecel": f"{t['emergency_decel']}",
                "speedFactor": f"normc({mean},{sd},{lo},{hi})",
                "carFollowModel": "Wiedemann",
                "security": f"{traffic.security}",
                "estimation": f"{traffic.estimation}",
            },
        )
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


@dataclass(frozen=True)
class Demand:
    """Vehicles to insert, sorted by departure time; vehicle id = row index."""

    depart_s: np.ndarray  # departure time on the SUMO clock [s]
    direction: np.ndarray  # 0 eastbound, 1 westbound
    vclass: np.ndarray  # index into parameters.VEHICLE_CLASSES
    depart_lane: np.ndarray  # 0 slow (right), 1 fast

    def __len__(self) -> int:
        return len(self.depart_s)


#: Arrivals are drawn per direction in chunks of this many (gap, class, lane) triples, so a
#: longer horizon only appends chunks. Part of the results contract: changing it changes
#: every demand.
DEMAND_CHUNK = 256


def _child_sequences(seq: np.random.SeedSequence, n: int) -> list[np.random.SeedSequence]:
    """Children 0..n-1 of ``seq``, as a first ``seq.spawn(n)`` makes them, without spawning.

    ``SeedSequence.spawn`` counts its children on the parent, so spawning twice from one
    sequence gives other children the second time; building them from the spawn key gives
    the same ones every time.
    """
    return [
        np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, i), pool_size=seq.pool_size) for i in range(n)
    ]


def _demand_sequence(seed) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, np.random.Generator):  # stands for its seed sequence, as Generator.spawn does
        return seed.bit_generator.seed_seq
    if isinstance(seed, (int, np.integer)):
        return np.random.SeedSequence(int(seed))
    raise TypeError(f"demand seed must be a SeedSequence, Generator or int, not {type(seed).__name__}")


def _direction_arrivals(
    rng: np.random.Generator, rate_vps: float, horizon_s: float, class_cdf: np.ndarray, slow_by_class: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Departure times [s], classes and lanes of one direction's Poisson arrivals before horizon_s.

    Every chunk draws DEMAND_CHUNK gaps, then as many class and lane uniforms, so arrival
    i's time, class and lane do not depend on the horizon.
    """
    times, classes, lanes = [], [], []
    t = 0.0
    while t < horizon_s:
        gaps = rng.exponential(1.0 / rate_vps, size=DEMAND_CHUNK)
        u_class = rng.random(DEMAND_CHUNK)
        u_lane = rng.random(DEMAND_CHUNK)
        chunk_t = t + np.cumsum(gaps)
        vclass = np.minimum(np.searchsorted(class_cdf, u_class, side="right"), class_cdf.size - 1)
        times.append(chunk_t)
        classes.append(vclass)
        lanes.append(u_lane >= slow_by_class[vclass])
        t = float(chunk_t[-1])
    times, classes, lanes = np.concatenate(times), np.concatenate(classes), np.concatenate(lanes)
    keep = times < horizon_s  # times increase: the kept arrivals are a prefix
    return times[keep], classes[keep], lanes[keep]


def generate_demand(traffic: TrafficConfig, horizon_s: float, seed) -> Demand:
    """Poisson arrivals per direction over ``[0, horizon_s)`` on the SUMO clock.

    The two-way flow is ``daily_volume * profile[hour]`` veh/h and each direction gets its
    share, or each direction has its ``hourly_flow_veh_h``; each arrival draws its class
    from the composition and its departure lane from the class's slow-lane probability.

    The demand is prefix-stable: for a longer horizon it begins with the shorter horizon's
    demand, the same vehicles with the same ids, classes, lanes and departure times. Each
    direction draws from a stream of its own (child 0 eastbound, child 1 westbound of the
    demand seed) in fixed-size chunks (:data:`DEMAND_CHUNK`) of gaps, class and lane
    draws, so its arrivals before a time do not depend on the horizon. The two directions
    are merged in departure order (ties: eastbound first, then draw order) and the id is the
    row after merging: the arrivals before ``horizon_s`` are exactly the rows that sort
    before every later arrival, so a longer horizon only appends rows.

    Parameters
    ----------
    traffic : TrafficConfig
        Flow, direction split, class composition and slow-lane probabilities.
    horizon_s : float
        End of the demand on the SUMO clock [s] (warm-up included).
    seed : numpy.random.SeedSequence, Generator or int
        The demand's seed (for a run: child 0 of the realisation's traffic stream, see
        :func:`session_for`). A Generator stands for its seed sequence, as
        ``Generator.spawn`` takes it; its state is not used.

    Returns
    -------
    Demand
        Sorted by departure time; vehicle id = row index.
    """
    rates = traffic.arrival_rates()
    class_cdf = np.cumsum(traffic.composition.as_array())
    class_cdf = class_cdf / class_cdf[-1]
    slow = traffic.slow_lane_departure.as_array()
    streams = _child_sequences(_demand_sequence(seed), 2)
    parts = []
    for direction, rate in enumerate(rates):
        if rate <= 0:
            continue
        times, vclass, fast = _direction_arrivals(
            np.random.default_rng(streams[direction]), rate, float(horizon_s), class_cdf, slow
        )
        parts.append(
            (times, np.full(times.size, direction, dtype=np.int8), vclass.astype(np.int8), fast.astype(np.int8))
        )
    if not parts:
        empty = np.zeros(0)
        return Demand(empty, empty.astype(np.int8), empty.astype(np.int8), empty.astype(np.int8))
    depart, direction, vclass, lane = (np.concatenate([p[k] for p in parts]) for k in range(4))
    order = np.lexsort((direction, depart))  # by departure, then direction; stable within one
    return Demand(depart[order], direction[order], vclass[order], lane[order])


def routes_xml(demand: Demand, layout: RoadLayout = DEFAULT_LAYOUT) -> str:
    """SUMO route file: two routes and one vehicle element per arrival."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<routes>"]
    for d, edges in enumerate(layout.routes):
        lines.append(f'    <route id="r{d}" edges="{" ".join(edges)}"/>')
    names = P.VEHICLE_CLASSES
    for i in range(len(demand)):
        lines.append(
            f'    <vehicle id="{i}" type="{names[demand.vclass[i]]}" route="r{demand.direction[i]}" '
            f'depart="{demand.depart_s[i]:.3f}" departLane="{demand.depart_lane[i]}" '
            'departSpeed="desired" departPos="base"/>'
        )
    lines.append("</routes>")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------
# Session
# ---------------------------------------------------------------------------
def _safety_count(statistics_file: Path, key: str) -> int:
    """A count from the <safety> element of SUMO's --statistic-output (0 if absent)."""
    if not statistics_file.is_file():
        return 0
    try:
        node = ET.parse(statistics_file).getroot().find("safety")
    except ET.ParseError:
        return 0
    return int(node.get(key, 0)) if node is not None else 0


@dataclass
class TrafficStats:
    """Counters SUMO reports while the session runs."""

    collisions: int = 0
    teleports: int = 0
    emergency_stops: int = 0
    emergency_brakings: int = 0
    departed: int = 0
    arrived: int = 0
    backlog_max: int = 0
    steps: int = 0
    vehicles_in_window_sum: int = 0
    extra: dict = field(default_factory=dict)
    #: what happened to the traffic during the run, in order: dicts with ``t`` [s, session
    #: time], ``event``, ``vehicle_id``, ``direction``, ``lane``, ``x`` [m], ``mean_ms`` and
    #: ``gust_ms`` [m/s] (an operation decision's reading) and ``detail``
    events: list = field(default_factory=list)
    #: vehicles taken off the approach by a ban or a closure (they never reach the bridge)
    kept_off: int = 0


@dataclass(frozen=True)
class ScheduledIncident:
    """An incident on the session's clock: the vehicle ``vehicle_id`` stops at ``x`` [m] in
    ``lane`` of ``direction`` from session time ``start_s`` for ``duration_s`` [s]."""

    vehicle_id: int
    vclass: int
    direction: int
    lane: int
    x: float
    start_s: float
    duration_s: float


@dataclass(frozen=True)
class ScheduledClosure:
    """A lane closure on the session's clock: ``lane`` of ``direction`` closed on ``edges``
    (the window edges between ``x_start`` and ``x_end`` [m]) from session time ``start_s``
    to ``end_s`` [s]."""

    direction: int
    lane: int
    x_start: float
    x_end: float
    start_s: float
    end_s: float
    edges: tuple


#: where each bridge edge begins along x [m] (its lane positions count from there, against
#: the direction of travel for the westbound edge)
_BRIDGE_EDGE_START_X = (-P.NETWORK_WINDOW_MARGIN_M, P.DECK_LENGTH_M + P.NETWORK_WINDOW_MARGIN_M)


class TrafficSession:
    """One libsumo simulation of the Great Belt carriageways.

    Parameters
    ----------
    traffic : TrafficConfig
        Demand and SUMO settings.
    speed_limit_kmh : float
        Speed limit on every edge, set at run time (from the wind rule).
    duration_s : float
        Recorded duration after the warm-up [s]; demand is generated for warm-up plus
        duration plus the time to clear the approach.
    seed : int
        SUMO's seed; the demand is drawn from ``demand_seed``.
    demand_seed : numpy.random.SeedSequence, Generator or int
        Seed of the arrivals, classes and departure lanes (:func:`generate_demand`).
    run_dir : Path, optional
        Where the per-run SUMO files go (a temporary folder by default).
    incidents : sequence of IncidentConfig, optional
        Vehicles that stop on the deck (their ids follow the demand's).
    incident_offset_s : float
        Session time [s] at which the incidents' ``start_s`` counts from (the run-up).
    operation : sequence of bridgesim.traffic.operation.Decision, optional
        The wind-responsive operation's decisions on the session clock, carried out at
        their time (limits on every edge; banned classes, or everyone while closed, taken
        off the approach before they reach the bridge).
    banned_at_start : collection of int
        Class indices banned from the start.
    lane_closures : sequence of LaneClosureConfig, optional
        Lanes closed over a stretch for a while (``start_s`` counts from
        ``incident_offset_s``, as the incidents'); the network's window edges are split at
        their ends (:class:`RoadLayout`).

    Time ``t`` of the frames is 0 at the end of the warm-up. Only one session may be open
    per process (libsumo is a singleton): opening a second raises.
    """

    _open_in_process = False

    def __init__(
        self,
        traffic: TrafficConfig,
        speed_limit_kmh: float,
        duration_s: float,
        seed: int,
        demand_seed,
        run_dir: Path | None = None,
        read_accel: bool = True,
        vehicle_types: dict | None = None,
        incidents=(),
        incident_offset_s: float = 0.0,
        operation=(),
        banned_at_start=(),
        lane_closures=(),
    ):
        self.traffic = traffic
        self.vehicle_types = P.VEHICLE_TYPES if vehicle_types is None else vehicle_types
        self.class_length = np.array([float(self.vehicle_types[c]["length"]) for c in P.VEHICLE_CLASSES])
        self.speed_limit_ms = P.kmh_to_ms(speed_limit_kmh)
        self.duration_s = float(duration_s)
        self.seed = int(seed) % (2**31 - 1)
        self.margin = traffic.entry_margin_m
        self.read_accel = read_accel  # the coupled solver does not need it: one getter less a vehicle
        horizon = traffic.warmup_s + self.duration_s + 60.0
        self.demand = generate_demand(traffic, horizon, demand_seed)
        self._tmp = None
        if run_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="bridgesim-sumo-")
            run_dir = Path(self._tmp.name)
        self.run_dir = Path(run_dir)
        self.stats = TrafficStats()
        self.sumo = None
        self._stderr_saved = None
        self._stderr_log = None
        self.t = -traffic.warmup_s
        # incidents: vehicles of their own, numbered after the demand's (the frames' ids
        # index these per-vehicle arrays)
        self.operation = sorted(operation, key=lambda d: d.t)
        self._next_decision = 0
        self._banned = set(int(c) for c in banned_at_start)
        self._closed = False
        n = len(self.demand)
        self.incidents = tuple(
            ScheduledIncident(
                vehicle_id=n + k,
                vclass=P.VEHICLE_CLASSES.index(inc.vclass),
                direction=0 if inc.direction == "eastbound" else 1,
                lane=int(inc.lane),
                x=float(inc.x_m),
                start_s=float(incident_offset_s + inc.start_s),
                duration_s=float(inc.duration_s),
            )
            for k, inc in enumerate(incidents)
        )
        self._incidents_started = set()
        self._incidents_departed = set()
        self.layout = RoadLayout.for_closures(lane_closures)
        self.closures = tuple(
            ScheduledClosure(
                direction=(d := 0 if c.direction == "eastbound" else 1),
                lane=int(c.lane),
                x_start=float(c.x_start_m),
                x_end=float(c.x_end_m),
                start_s=float(incident_offset_s + c.start_s),
                end_s=float(incident_offset_s + c.start_s + c.duration_s),
                edges=self.layout.edges_within(d, c.x_start_m, c.x_end_m),
            )
            for c in lane_closures
        )
        # (session time, closes?, closure), in time order; openings before closings at a tie
        self._closure_actions = sorted(
            [(c.start_s, True, k) for k, c in enumerate(self.closures)]
            + [(c.end_s, False, k) for k, c in enumerate(self.closures)],
            key=lambda a: (a[0], a[1]),
        )
        self._next_closure_action = 0
        self._lane_permissions = {}
        self._direction = np.concatenate([self.demand.direction, [i.direction for i in self.incidents]]).astype(np.int8)
        self._vclass = np.concatenate([self.demand.vclass, [i.vclass for i in self.incidents]]).astype(np.int8)
        self._length = self.class_length[self._vclass] if len(self._vclass) else np.zeros(0)

    @classmethod
    def from_scenario(
        cls,
        scenario: Scenario,
        speed_limit_kmh: float,
        seed_sequence: np.random.SeedSequence,
        run_dir: Path | None = None,
        read_accel: bool = True,
    ) -> TrafficSession:
        """A session of ``scenario.duration_s`` on the traffic stream ``seed_sequence``.

        Superseded by :func:`session_for`, which every entry point should use (it covers
        the run-up as runs do); kept until the last callers have moved.
        """
        demand_seq, sumo_seed = _session_seeds(seed_sequence)
        return cls(scenario.traffic, speed_limit_kmh, scenario.duration_s, sumo_seed, demand_seq, run_dir, read_accel)

    @property
    def n_vehicle_ids(self) -> int:
        """How many vehicle ids the frames may show: the demand's and the incidents'."""
        return len(self._vclass)

    # -- lifecycle ---------------------------------------------------------
    def start(self) -> TrafficSession:
        if TrafficSession._open_in_process:
            raise RuntimeError("a TrafficSession is already open in this process (libsumo is one per process)")
        net = build_network(layout=self.layout)
        vtypes = self.run_dir / "vtypes.add.xml"
        vtypes.write_text(vtypes_xml(self.traffic, self.vehicle_types))
        routes = self.run_dir / "demand.rou.xml"
        routes.write_text(routes_xml(self.demand, self.layout))
        self.sumo = import_libsumo()
        dt = self.traffic.dt_s
        args = [
            _sumo_binary("sumo"),
            "--net-file",
            str(net),
            "--route-files",
            str(routes),
            "--additional-files",
            str(vtypes),
            "--step-length",
            f"{dt}",
            "--seed",
            str(self.seed),
            "--begin",
            "0",
            "--lanechange.duration",
            f"{self.traffic.lane_change_duration_s}",
            "--no-step-log",
            "true",
            "--duration-log.disable",
            "true",
            "--collision.action",
            "warn",
            "--message-log",
            str(self.run_dir / "sumo-messages.log"),
            "--error-log",
            str(self.run_dir / "sumo-errors.log"),
            "--no-warnings",
            "false",
            "--statistic-output",
            str(self.run_dir / "sumo-statistics.xml"),
        ]
        sys.stderr.flush()
        self._stderr_saved = os.dup(2)
        self._stderr_log = os.open(self.run_dir / "sumo-console.log", os.O_WRONLY | os.O_CREAT | os.O_APPEND)
        self.sumo.start(args)
        TrafficSession._open_in_process = True
        for edges in self.layout.routes:
            for edge in edges:
                self.sumo.edge.setMaxSpeed(edge, self.speed_limit_ms)
        for d, edges in enumerate(self.layout.routes):  # an incident's vehicle starts on a window edge
            for k in range(len(edges) - 2):
                self.sumo.route.add(_incident_route(d, k), list(edges[1 + k :]))
        n_warm = int(round(self.traffic.warmup_s / dt))
        for k in range(n_warm):
            self.t = round(-self.traffic.warmup_s + k * dt, 9)
            if self._banned:  # bans in force from the start act in the warm-up too
                self._keep_off()
            if self._closure_actions:  # and closures may begin before the record
                self._close_and_open_lanes()
            self._advance()
        self.t = 0.0
        # counters cover the recorded window only; the events log keeps what happened before
        self.stats = TrafficStats(events=self.stats.events)
        return self

    def close(self) -> None:
        if self.sumo is not None and TrafficSession._open_in_process:
            self.sumo.close()
            TrafficSession._open_in_process = False
            self.stats.emergency_brakings = _safety_count(self.run_dir / "sumo-statistics.xml", "emergencyBraking")
        if self._stderr_saved is not None:
            os.close(self._stderr_saved)
            os.close(self._stderr_log)
            self._stderr_saved = None
        self.sumo = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> TrafficSession:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    # -- stepping ----------------------------------------------------------
    def _advance(self) -> None:
        sim = self.sumo.simulation
        # SUMO writes its warnings (emergency braking at insertion, mostly) both to the run's
        # error log and to the console; the console copy goes to the run folder too, so a
        # run prints only its own output. Errors still raise as exceptions.
        os.dup2(self._stderr_log, 2)
        try:
            self.sumo.simulationStep()
        finally:
            os.dup2(self._stderr_saved, 2)
        self.stats.collisions += sim.getCollidingVehiclesNumber()
        self.stats.teleports += sim.getStartingTeleportNumber()
        self.stats.emergency_stops += sim.getEmergencyStoppingVehiclesNumber()
        self.stats.departed += sim.getDepartedNumber()
        self.stats.arrived += sim.getArrivedNumber()
        self.stats.backlog_max = max(self.stats.backlog_max, sim.getPendingVehicles().__len__())
        self.stats.steps += 1

    def _start_incidents(self) -> None:
        """Add each incident's vehicle when its time comes: inserted at rest at its position
        with a stop of its duration there (SUMO's own stop: it drives on afterwards)."""
        dt = self.traffic.dt_s
        for k, inc in enumerate(self.incidents):
            if k in self._incidents_started or self.t + dt < inc.start_s - 1e-9:
                continue
            self._incidents_started.add(k)
            edge, pos = self.layout.edge_at(inc.direction, inc.x)
            vid = str(inc.vehicle_id)
            v = self.sumo.vehicle
            v.add(
                vid,
                _incident_route(inc.direction, edge),
                typeID=P.VEHICLE_CLASSES[inc.vclass],
                depart="now",
                departLane=str(inc.lane),
                departPos=f"{pos:.3f}",
                departSpeed="0",
            )
            v.setStop(
                vid, self.layout.bridge_edges(inc.direction)[edge], pos=pos, laneIndex=inc.lane, duration=inc.duration_s
            )
            self._event("incident_requested", inc, f"stop of {inc.duration_s:g} s")

    def _log(self, t: float, name: str, detail: str, inc: ScheduledIncident | None = None, **where) -> None:
        """An entry of ``stats.events``: an incident's vehicle, a place (``direction``,
        ``lane``, ``x``) or neither (-1 and null)."""
        self.stats.events.append(
            {
                "t": round(t, 9),
                "event": name,
                "vehicle_id": -1 if inc is None else inc.vehicle_id,
                "direction": where.get("direction", -1) if inc is None else inc.direction,
                "lane": where.get("lane", -1) if inc is None else inc.lane,
                "x": where.get("x") if inc is None else inc.x,
                "mean_ms": where.get("mean_ms"),
                "gust_ms": where.get("gust_ms"),
                "detail": detail,
            }
        )

    def _close_and_open_lanes(self) -> None:
        """Close or open the lanes whose time has come (``lane.setDisallowed``: a closed lane
        admits no vehicle class; opening restores what it admitted before)."""
        lanes = self.sumo.lane
        actions = self._closure_actions
        while self._next_closure_action < len(actions) and actions[self._next_closure_action][0] <= self.t + 1e-9:
            _, closes, k = actions[self._next_closure_action]
            self._next_closure_action += 1
            c = self.closures[k]
            for edge in c.edges:
                lane_id = f"{edge}_{c.lane}"
                if closes:
                    self._lane_permissions.setdefault(lane_id, lanes.getDisallowed(lane_id))
                    lanes.setDisallowed(lane_id, ["all"])
                else:
                    lanes.setDisallowed(lane_id, list(self._lane_permissions.pop(lane_id, ())))
            self._log(
                self.t,
                "lane_closed" if closes else "lane_opened",
                f"x {c.x_start:g} to {c.x_end:g} m",
                direction=c.direction,
                lane=c.lane,
                x=c.x_start,
            )

    def _event(self, name: str, inc: ScheduledIncident, detail: str) -> None:
        """An incident's event, at the end of the current step."""
        self._log(self.t + self.traffic.dt_s, name, detail, inc)

    def _log_incident_departures(self) -> None:
        """The step an incident's vehicle was inserted (it may wait for a gap)."""
        departed = set(self.sumo.simulation.getDepartedIDList())
        for k, inc in enumerate(self.incidents):
            if k in self._incidents_started and k not in self._incidents_departed and str(inc.vehicle_id) in departed:
                self._incidents_departed.add(k)
                self._event("incident_stopped", inc, f"stands {inc.duration_s:g} s from t, then drives on")

    def _operate(self) -> None:
        """Carry out the decisions due at the start of this step, then keep banned classes
        (everyone while closed) off the bridge: they are taken off the approach."""
        ops = self.operation
        while self._next_decision < len(ops) and ops[self._next_decision].t <= self.t + 1e-9:
            d = ops[self._next_decision]
            self._next_decision += 1
            if d.action == "speed_limit":
                self.speed_limit_ms = P.kmh_to_ms(d.value)
                for edges in self.layout.routes:
                    for edge in edges:
                        self.sumo.edge.setMaxSpeed(edge, self.speed_limit_ms)
            elif d.action == "ban":
                self._banned.add(int(d.value))
            elif d.action == "lift_ban":
                self._banned.discard(int(d.value))
            elif d.action == "close":
                self._closed = True
            elif d.action == "reopen":
                self._closed = False
            detail = P.VEHICLE_CLASSES[int(d.value)] if d.action in ("ban", "lift_ban") else ""
            if d.action == "speed_limit":
                detail = f"{d.value:g} km/h"
            self._log(self.t, d.action, detail, mean_ms=float(d.mean_ms), gust_ms=float(d.gust_ms))
        if self._banned or self._closed:
            self._keep_off()

    def _keep_off(self) -> None:
        """Take banned vehicles (everyone while closed) off the approach edges."""
        v = self.sumo.vehicle
        for edges in self.layout.routes:
            for vid in self.sumo.edge.getLastStepVehicleIDs(edges[0]):
                if self._closed or int(self._vclass[int(vid)]) in self._banned:
                    v.remove(vid)
                    self.stats.kept_off += 1

    def step(self) -> TrafficFrame:
        """Advance one traffic step and return the vehicles in the window."""
        if self.operation or self._banned:
            self._operate()
        if self._closure_actions:
            self._close_and_open_lanes()
        if self.incidents:
            self._start_incidents()
        self._advance()
        if self.incidents:
            self._log_incident_departures()
        self.t = round(self.t + self.traffic.dt_s, 9)
        return self.frame()

    def frame(self) -> TrafficFrame:
        """The vehicles in the deck window at the current step."""
        v = self.sumo.vehicle
        get_ids = self.sumo.edge.getLastStepVehicleIDs
        ids = ()
        for edge in self.layout.all_bridge_edges:
            ids += get_ids(edge)
        n = len(ids)
        vid = np.fromiter((int(i) for i in ids), dtype=np.int64, count=n)
        pos = np.array([v.getPosition(i) for i in ids], dtype=np.float64).reshape(n, 2)
        speed = np.fromiter((v.getSpeed(i) for i in ids), dtype=np.float64, count=n)
        accel = np.fromiter((v.getAcceleration(i) for i in ids), dtype=np.float64, count=n) if self.read_accel else None
        lane = np.fromiter((v.getLaneIndex(i) for i in ids), dtype=np.int8, count=n)
        direction = self._direction[vid]
        x = pos[:, 0]
        rear = x - DIRECTION_SIGN[direction] * self._length[vid]
        lo, hi = -self.margin, P.DECK_LENGTH_M + self.margin
        inside = (np.maximum(x, rear) >= lo) & (np.minimum(x, rear) <= hi)
        y = pos[:, 1] + _NET_TO_DECK_Y[direction]
        self.stats.vehicles_in_window_sum += int(inside.sum())
        return TrafficFrame(
            t=self.t,
            vehicle_id=vid[inside],
            vclass=self._vclass[vid[inside]],
            direction=direction[inside],
            lane=lane[inside],
            y=y[inside],
            x=x[inside],
            speed=speed[inside],
            accel=accel[inside] if accel is not None else None,
        )

    def run(self, duration_s: float | None = None):
        """Yield frames until ``duration_s`` (default: the session's duration)."""
        n = int(round((self.duration_s if duration_s is None else duration_s) / self.traffic.dt_s))
        for _ in range(n):
            yield self.step()


def _incident_route(direction: int, window_edge: int) -> str:
    """Route id of an incident's vehicle that starts on window edge ``window_edge`` of ``direction``."""
    return f"incident{direction}" if window_edge == 0 else f"incident{direction}.{window_edge}"


def _session_seeds(traffic_stream: np.random.SeedSequence) -> tuple[np.random.SeedSequence, int]:
    """The demand's seed sequence and SUMO's seed, children 0 and 1 of the traffic stream.

    The same stream always gives the same pair (:func:`_child_sequences`); they equal
    those of ``traffic_stream.spawn(2)`` on a fresh stream.
    """
    demand_seq, sumo_seq = _child_sequences(traffic_stream, 2)
    return demand_seq, int(sumo_seq.generate_state(1)[0])


def session_for(
    scenario: Scenario,
    speed_limit_kmh: float,
    streams: SeedStreams,
    run_dir: Path | None = None,
    read_accel: bool = True,
    operation=(),
    banned_at_start=(),
) -> TrafficSession:
    """The traffic session of one realisation, as its T and WT runs see it.

    Every entry point (runs, the ``traffic`` command, benchmarks, tests) makes a
    realisation's session here, so they all see the same vehicles with the same ids and
    departure times, and the same SUMO seed.

    Parameters
    ----------
    scenario : Scenario
        The scenario; its ``traffic`` section, ``solver.run_up_s`` and ``duration_s`` [s]
        are used.
    speed_limit_kmh : float
        Speed limit on every edge [km/h] (``scenario.wind.speed_limit_kmh`` of the
        realisation's mean wind).
    streams : SeedStreams
        The realisation's streams (:func:`bridgesim.seeds.seed_streams`); the demand and
        SUMO's seed come from ``streams.traffic``.
    run_dir : Path, optional
        Where the SUMO files go (a temporary folder by default).
    read_accel : bool, optional
        Whether frames carry the vehicles' accelerations (the coupled solver does not
        need them).
    operation, banned_at_start : optional
        The wind-responsive operation's decisions and the classes banned from the start
        (bridgesim.traffic.operation; a realisation's from ``inputs.operation_schedule``).

    Returns
    -------
    TrafficSession
        Not started. It lasts ``solver.run_up_s + duration_s`` after the warm-up; frame
        time ``t`` [s] is 0 at the end of the warm-up, i.e. at the start of the run-up, so
        a run's time is ``t - solver.run_up_s``.
    """
    demand_seq, sumo_seed = _session_seeds(streams.traffic)
    return TrafficSession(
        scenario.traffic,
        speed_limit_kmh,
        scenario.solver.run_up_s + scenario.duration_s,
        sumo_seed,
        demand_seq,
        run_dir,
        read_accel,
        scenario.vehicles.sumo_types(),
        incidents=scenario.traffic.incidents,
        incident_offset_s=scenario.solver.run_up_s,
        operation=operation,
        banned_at_start=banned_at_start,
        lane_closures=scenario.traffic.lane_closures,
    )


def realisation_speed_limit(scenario: Scenario, streams: SeedStreams) -> tuple[float, float]:
    """The mean wind speed of a realisation [m/s] and the speed limit it implies [km/h].

    Raises
    ------
    BridgeClosedError
        When the mean wind is above the closure speed.
    """
    mean_speed = scenario.wind.resolve_mean_speed(streams.rng("mean_wind"))
    return mean_speed, scenario.wind.speed_limit_kmh(mean_speed)


# ---------------------------------------------------------------------------
# SUMO alone: what crossed the deck
# ---------------------------------------------------------------------------
def crossing_summary(n_vehicles: int, frames, class_length: np.ndarray | None = None) -> dict:
    """Reduce a stream of traffic frames to per-vehicle arrays and per-step deck occupancy.

    Parameters
    ----------
    n_vehicles : int
        Length of the demand (vehicle ids are its row indices).
    frames : iterable of TrafficFrame
        The frames to reduce.
    class_length : ndarray, optional
        Vehicle length of each class [m]; default :data:`CLASS_LENGTH_M` (a session's:
        ``session.class_length``).

    Returns
    -------
    dict
        ``first_x``, ``last_x``: first and last front-bumper position seen [m] (NaN if
        never seen); ``mean_speed``: mean speed while the front bumper is on the deck
        [m/s]; ``seen``: whether the vehicle was in any frame; ``touched``: whether any
        part of it was on the deck in some frame; ``on_deck``: per frame, the number of
        front bumpers on the deck.
    """
    lengths = CLASS_LENGTH_M if class_length is None else np.asarray(class_length, dtype=float)
    first_x = np.full(n_vehicles, np.nan)
    last_x = np.full(n_vehicles, np.nan)
    speed_sum = np.zeros(n_vehicles)
    speed_n = np.zeros(n_vehicles)
    touched = np.zeros(n_vehicles, dtype=bool)
    on_deck = []
    for f in frames:
        ids = f.vehicle_id
        new = np.isnan(first_x[ids])
        first_x[ids[new]] = f.x[new]
        last_x[ids] = f.x
        deck = (f.x >= 0) & (f.x <= P.DECK_LENGTH_M)
        np.add.at(speed_sum, ids[deck], f.speed[deck])
        np.add.at(speed_n, ids[deck], 1)
        rear = f.x - DIRECTION_SIGN[f.direction] * lengths[f.vclass]
        touched[ids[(np.maximum(f.x, rear) >= 0) & (np.minimum(f.x, rear) <= P.DECK_LENGTH_M)]] = True
        on_deck.append(int(deck.sum()))
    return {
        "first_x": first_x,
        "last_x": last_x,
        "mean_speed": speed_sum / np.maximum(speed_n, 1),
        "seen": ~np.isnan(first_x),
        "touched": touched,
        "on_deck": np.array(on_deck, dtype=np.int64),
    }


@dataclass(frozen=True)
class TrafficSummary:
    """What SUMO alone put on the deck in the recorded window of one realisation.

    Attributes
    ----------
    scenario : str
        Scenario name.
    realisation : int
        Realisation index.
    mean_wind_ms : float
        The realisation's mean wind speed [m/s].
    speed_limit_kmh : float
        Speed limit it implies [km/h].
    warmup_s, run_up_s, duration_s : float
        SUMO's warm-up, the run-up and the recorded window [s] (as in the T and WT runs).
    hourly_volume : float
        Two-way demand [veh/h].
    n_demand : int
        Vehicles in the demand (warm-up, run-up, window and the time to clear).
    wall_s : float
        Wall time of SUMO, warm-up included [s].
    on_deck_mean, on_deck_max : float, int
        Vehicles whose front bumper is on the deck, per step of the window [-].
    crossed : ndarray of int, shape (n_classes, 2)
        Vehicles of each class (rows in ``parameters.VEHICLE_CLASSES`` order) whose
        front bumper passed the deck's exit end in the window, eastbound and westbound.
    mean_speed_kmh : ndarray of float, shape (n_classes,)
        Mean speed on the deck of those vehicles [km/h] (NaN for a class without any).
    on_deck_ids : ndarray of int64
        Ids of the vehicles any part of which was on the deck in the window.
    stats : TrafficStats
        SUMO's counters over run-up and window (emergency brakings include the warm-up).
    """

    scenario: str
    realisation: int
    mean_wind_ms: float
    speed_limit_kmh: float
    warmup_s: float
    run_up_s: float
    duration_s: float
    hourly_volume: float
    n_demand: int
    wall_s: float
    on_deck_mean: float
    on_deck_max: int
    crossed: np.ndarray
    mean_speed_kmh: np.ndarray
    on_deck_ids: np.ndarray
    stats: TrafficStats

    @property
    def real_time_factor(self) -> float:
        """Simulated run-up and window over SUMO's wall time [-]."""
        return (self.run_up_s + self.duration_s) / self.wall_s if self.wall_s > 0 else float("inf")


def simulate_traffic(scenario: Scenario, realisation: int, run_dir: Path | None = None) -> TrafficSummary:
    """Run SUMO alone for one realisation, exactly as its T and WT runs do, and summarise it.

    The session is :func:`session_for` the realisation's streams and speed limit, so it
    carries the same vehicles (ids, classes, lanes, departure times) and SUMO seed as the
    runs. The run-up is stepped but not summarised: the summary covers the recorded window
    ``(0, duration_s]`` of the runs.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    realisation : int
        Realisation index (>= 0).
    run_dir : Path, optional
        Where the SUMO files go (a temporary folder by default).

    Returns
    -------
    TrafficSummary

    Raises
    ------
    ScenarioError
        Traffic switched off in the scenario, or a negative realisation.
    BridgeClosedError
        The realisation's mean wind is above the closure speed.
    """
    from itertools import islice

    if not scenario.traffic.enabled:
        raise ScenarioError("traffic.enabled is false in this scenario: there is no traffic to simulate")
    if realisation < 0:
        raise ScenarioError(f"realisation must be >= 0, got {realisation}")
    streams = seed_streams(scenario.seed, realisation)
    mean_speed, limit = realisation_speed_limit(scenario, streams)
    session = session_for(scenario, limit, streams, run_dir=run_dir, read_accel=False)
    n_run_up = int(round(scenario.solver.run_up_s / scenario.traffic.dt_s))
    t0 = time.perf_counter()
    with session:
        frames = session.run()
        for _ in islice(frames, n_run_up):
            pass
        summary = crossing_summary(session.n_vehicle_ids, frames, session.class_length)
    wall = time.perf_counter() - t0
    demand = session.demand
    east = demand.direction == 0
    L = P.DECK_LENGTH_M
    # the front bumper passed the exit end of the deck inside the recorded window
    crossed = np.where(
        east, (summary["first_x"] < L) & (summary["last_x"] >= L), (summary["first_x"] > 0) & (summary["last_x"] <= 0)
    )
    n_classes = len(P.VEHICLE_CLASSES)
    counts = np.zeros((n_classes, 2), dtype=np.int64)
    speeds = np.full(n_classes, np.nan)
    for k in range(n_classes):
        sel = crossed & (demand.vclass == k)
        counts[k] = int((sel & east).sum()), int((sel & ~east).sum())
        if sel.any():
            speeds[k] = 3.6 * summary["mean_speed"][sel].mean()
    on_deck = summary["on_deck"]
    return TrafficSummary(
        scenario=scenario.name,
        realisation=int(realisation),
        mean_wind_ms=mean_speed,
        speed_limit_kmh=limit,
        warmup_s=scenario.traffic.warmup_s,
        run_up_s=scenario.solver.run_up_s,
        duration_s=scenario.duration_s,
        hourly_volume=scenario.traffic.hourly_volume(),
        n_demand=len(demand),
        wall_s=wall,
        on_deck_mean=float(on_deck.mean()) if on_deck.size else 0.0,
        on_deck_max=int(on_deck.max()) if on_deck.size else 0,
        crossed=counts,
        mean_speed_kmh=speeds,
        on_deck_ids=np.flatnonzero(summary["touched"]).astype(np.int64),
        stats=session.stats,
    )


class SteppedAhead:
    """A TrafficSession stepped in a thread of its own, one step ahead of its consumer.

    The coupled solver needs frame k + 1 only after it has integrated up to step k, and its
    kernel releases the GIL; so SUMO's step k + 1 and the integration of step k can run on
    two cores, and SUMO's warm-up can run while the solver sets up. Every libsumo call goes
    through the one thread (libsumo is not documented as safe to call from several). The
    frames, and therefore the results, are the same as when stepping in line:
    ``threaded=False`` does exactly that, with the same interface.

    Use: :meth:`start` (returns at once when threaded), :meth:`frame` (the first frame,
    once started), then per step :meth:`request_step` (returns at once) and
    :meth:`next_frame` (waits for it); :meth:`close` at the end or on failure.
    ``busy_s`` is the time spent in libsumo and frame assembly, wherever it ran.
    """

    def __init__(self, session: TrafficSession, threaded: bool):
        from concurrent.futures import ThreadPoolExecutor

        self.session = session
        self.threaded = bool(threaded)
        self.busy_s = 0.0
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sumo") if threaded else None
        self._pending = None
        self._switch_interval = None
        if threaded:
            # libsumo holds the interpreter lock through each call; by default the waiting
            # thread gets it back only after 5 ms. 0.5 ms hands it over after about one SUMO
            # step, so the solver's own Python (mostly its set-up) is not starved.
            self._switch_interval = sys.getswitchinterval()
            sys.setswitchinterval(min(self._switch_interval, P.TRAFFIC_THREAD_SWITCH_INTERVAL_S))

    def _timed(self, fn):
        t0 = time.perf_counter()
        try:
            return fn()
        finally:
            self.busy_s += time.perf_counter() - t0

    def _begin(self, fn) -> None:
        """Run fn in the thread (collected by _finish), or now when in line."""
        if self._pending is not None:  # a frame not collected would be a step lost
            raise RuntimeError("SteppedAhead: the previous call's result was not collected")
        if self._pool is None:
            self._pending = self._timed(fn)
        else:
            self._pending = self._pool.submit(self._timed, fn)

    def _finish(self):
        pending, self._pending = self._pending, None
        if self._pool is not None and pending is not None:
            return pending.result()
        return pending

    def start(self) -> SteppedAhead:
        self._begin(self.session.start)
        return self

    def frame(self) -> TrafficFrame:
        self._finish()
        self._begin(self.session.frame)
        return self._finish()

    def request_step(self) -> None:
        """Begin the next step (in line: it is taken by next_frame)."""
        if self._pool is not None:
            self._begin(self.session.step)

    def next_frame(self) -> TrafficFrame:
        """The frame after the next step (waits for a requested step to finish)."""
        if self._pending is None:
            self._begin(self.session.step)
        return self._finish()

    def close(self) -> None:
        try:
            pending, self._pending = self._pending, None
            if self._pool is not None and pending is not None:
                pending.exception()  # a failure elsewhere: let the step finish first
            self._begin(self.session.close)
            self._finish()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None
            if self._switch_interval is not None:
                sys.setswitchinterval(self._switch_interval)
                self._switch_interval = None
