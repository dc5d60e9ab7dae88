"""Where a realisation's traffic frames come from: SUMO, or none.

The pipeline (:func:`bridgesim.studies.realisation.integrate`) reads one
:class:`~bridgesim.traffic.frames.TrafficFrame` per traffic step from a source with ``first()``,
``next(k)``, ``prefetch()`` and ``close()`` and the ``busy_s`` and ``stats`` the runs row
reports: :class:`SumoTraffic` (a libsumo session, stepped in a thread of its own or in
line) or :class:`NoTraffic` (scenario W, or traffic off). :func:`sumo_traffic` starts the
realisation's session; :func:`traffic_thread_wanted` reads ``solver.traffic_thread``;
:func:`traffic_key` tells which runs one session may feed.
"""

from __future__ import annotations

import json
import os

import numpy as np

from ..traffic.frames import TrafficFrame, empty_frame
from .inputs import Plan, RealisationInputs


class NoTraffic:
    """Frames without vehicles, one per traffic step (scenario W)."""

    busy_s = 0.0
    stats = None

    def __init__(self, dt_traffic: float):
        self.dt = float(dt_traffic)

    def first(self) -> TrafficFrame:
        return empty_frame(0.0)

    def next(self, k: int) -> TrafficFrame:
        return empty_frame(k * self.dt)

    def prefetch(self) -> None:
        pass

    def close(self) -> None:
        pass


class SumoTraffic:
    """Frames from a libsumo session, stepped in a thread of its own or in line.

    ``prefetch`` begins the next SUMO step (in its thread) while the solver integrates the
    current one; ``next`` collects it. Same frames either way.
    """

    def __init__(self, session, threaded: bool):
        from ..traffic.sumo import SteppedAhead

        self.session = session
        self.stepper = SteppedAhead(session, threaded)
        self.stepper.start()

    @property
    def busy_s(self) -> float:
        return self.stepper.busy_s

    @property
    def stats(self):
        return self.session.stats

    def first(self) -> TrafficFrame:
        return self.stepper.frame()

    def next(self, k: int) -> TrafficFrame:
        return self.stepper.next_frame()

    def prefetch(self) -> None:
        self.stepper.request_step()

    def close(self) -> None:
        self.stepper.close()


def traffic_thread_wanted(setting: str, concurrent_runs: int = 1) -> bool:
    """Whether SUMO gets a thread of its own (``solver.traffic_thread``).

    ``auto``: yes when the process may use at least two cores per concurrent run; a study
    with a worker per core gains nothing from it (the cores are already busy).
    """
    if setting != "auto":
        return setting == "on"
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return cores >= 2 * max(int(concurrent_runs), 1)


def sumo_traffic(inputs: RealisationInputs, threaded: bool) -> SumoTraffic:
    """Start the realisation's SUMO session (its warm-up runs in the thread when threaded).

    The session is :func:`bridgesim.traffic.sumo.session_for`, the one every entry point uses:
    the same demand, ids, departure times and SUMO seed as ``bridgesim traffic``.
    """
    from ..traffic.sumo import session_for

    pl = inputs.plan
    decisions, banned = inputs.operation or ((), ())
    session = session_for(
        pl.scenario, pl.speed_limit_kmh, pl.streams, read_accel=False, operation=decisions, banned_at_start=banned
    )
    return SumoTraffic(session, threaded)


def traffic_key(pl: Plan) -> str:
    """What SUMO's session of a planned run with traffic is made from, as one text: runs
    with equal keys see the same frames, so one session may feed them all.

    It holds every input :func:`sumo_traffic` passes on (the traffic section, the vehicle
    types, the horizon, the traffic stream, the speed limit) and, with the wind-responsive
    operation, what its decisions are drawn from (the operation, wind, turbulence and
    bridge sections, the mean wind and the turbulence stream): more than the session reads,
    never less, so equal keys are equal sessions. The T and WT runs of one realisation have
    equal keys; so do the runs of scenarios that differ only in what SUMO does not read
    (the mechanisms, the solver's step, the outputs).
    """
    sc = pl.scenario

    def stream(seq):
        return [str(seq.entropy), list(map(int, seq.spawn_key))]

    parts = {
        "traffic": sc.traffic.model_dump(mode="json"),
        "vehicle_types": sc.vehicles.sumo_types(),
        "horizon_s": [sc.solver.run_up_s, sc.duration_s],
        "traffic_stream": stream(pl.streams.traffic),
        "speed_limit_kmh": pl.speed_limit_kmh,
        "operation": sc.operation.model_dump(mode="json"),
    }
    if sc.operation.wind_responsive:
        parts.update(
            wind=sc.wind.model_dump(mode="json"),
            turbulence=sc.turbulence.model_dump(mode="json"),
            bridge=sc.bridge.model_dump(mode="json"),
            mean_speed_ms=pl.mean_speed,
            turbulence_stream=stream(pl.streams.turbulence),
        )
    return json.dumps(parts, sort_keys=True, default=repr)


def session_inputs(inputs: RealisationInputs) -> str:
    """The inputs :func:`sumo_traffic` makes the session from, as one text (to check that
    runs given one session by their :func:`traffic_key` do have equal ones)."""
    pl = inputs.plan
    decisions, banned = inputs.operation or ((), ())
    return json.dumps([traffic_key(pl), [repr(d) for d in decisions], sorted(int(b) for b in banned)], default=repr)


# ---------------------------------------------------------------------------------------
# recorded frames: one SUMO run for every later run of the same traffic
# ---------------------------------------------------------------------------------------
#: the arrays of a frame a recording keeps (``accel`` is not read by the runs)
RECORDED_FIELDS = ("vehicle_id", "vclass", "direction", "lane", "y", "x", "speed")


class RecordingTraffic:
    """A source's frames, kept as they pass, for :func:`save_recording` once the run is done."""

    def __init__(self, source):
        self.source = source
        self.frames: list[TrafficFrame] = []

    @property
    def session(self):
        return self.source.session

    @property
    def busy_s(self) -> float:
        return self.source.busy_s

    @property
    def stats(self):
        return self.source.stats

    def first(self) -> TrafficFrame:
        frame = self.source.first()
        self.frames.append(frame)
        return frame

    def next(self, k: int) -> TrafficFrame:
        frame = self.source.next(k)
        self.frames.append(frame)
        return frame

    def prefetch(self) -> None:
        self.source.prefetch()

    def close(self) -> None:
        self.source.close()


class _Ids:
    """What :func:`build_run` reads of a session: how many vehicle ids the frames may show."""

    def __init__(self, n_vehicle_ids: int):
        self.n_vehicle_ids = int(n_vehicle_ids)


class ReplayedTraffic:
    """The frames of a recording (:func:`save_recording`), one per traffic step, and the
    counts SUMO reported: a run fed from it gives the numbers it gives fed by SUMO."""

    def __init__(self, path):
        import time

        from ..traffic.sumo import TrafficStats

        t0 = time.perf_counter()
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            self._t = data["t"]
            self._offsets = data["offsets"]
            self._arrays = {name: data[name] for name in RECORDED_FIELDS}
        self.session = _Ids(meta["n_vehicle_ids"])
        self.stats = TrafficStats(**meta["stats"])
        self.busy_s = time.perf_counter() - t0

    def _frame(self, k: int) -> TrafficFrame:
        a, b = self._offsets[k], self._offsets[k + 1]
        return TrafficFrame(t=float(self._t[k]), **{name: v[a:b] for name, v in self._arrays.items()})

    def first(self) -> TrafficFrame:
        return self._frame(0)

    def next(self, k: int) -> TrafficFrame:
        return self._frame(k)

    def prefetch(self) -> None:
        pass

    def close(self) -> None:
        pass


def recorded_traffic(frames_dir, inputs: RealisationInputs, threaded: bool):
    """The frames of a run with traffic when recordings are shared in ``frames_dir``: its
    recording, replayed, or SUMO's session, recorded as it goes.

    Returns
    -------
    frames : ReplayedTraffic or RecordingTraffic
    save_to : Path or None
        Where :func:`save_recording` is to write the frames once the runs are done (None
        for a replay). A recording that does not read (damaged since) is said on stderr and
        made anew.
    """
    import sys

    path = recording_path(frames_dir, inputs)
    if path.is_file():
        try:
            return ReplayedTraffic(path), None
        except Exception as err:
            print(f"bridgesim: the recorded traffic {path} does not read ({err}); SUMO runs it again", file=sys.stderr)
    return RecordingTraffic(sumo_traffic(inputs, threaded)), path


def recording_path(frames_dir, inputs: RealisationInputs):
    """Where the frames of a run's traffic are recorded in ``frames_dir``: named by the
    digest of its session's inputs (:func:`session_inputs`), the code's version and
    sources, the SUMO network's sources and SUMO's version, so that a recording is replayed only into runs of the
    same traffic made by the same code."""
    from importlib import metadata
    from pathlib import Path

    from ..cache import digest
    from ..provenance import code_version
    from ..results.tables import package_source_digest
    from ..traffic.sumo import network_sources_digest

    key = digest(
        session_inputs(inputs),
        code_version(),
        package_source_digest(),
        network_sources_digest(),
        metadata.version("libsumo"),
    )
    return Path(frames_dir) / f"frames-{key[:32]}.npz"


def save_recording(path, recording: RecordingTraffic) -> bool:
    """Write a finished run's frames and SUMO's counts (after the session closed) to
    ``path``, atomically; False (nothing written) when the counts would not read back
    equal or the file cannot be written (said on stderr: a recording only saves SUMO's
    time, so the runs it came from stand)."""
    import dataclasses
    import sys
    from pathlib import Path

    from ..traffic.sumo import TrafficStats

    stats = dataclasses.asdict(recording.stats)
    text = json.dumps({"n_vehicle_ids": recording.session.n_vehicle_ids, "stats": stats})
    if TrafficStats(**json.loads(text)["stats"]) != recording.stats:
        return False
    frames = recording.frames
    arrays = {name: np.concatenate([getattr(f, name) for f in frames]) for name in RECORDED_FIELDS}
    offsets = np.concatenate([[0], np.cumsum([len(f) for f in frames])]).astype(np.int64)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.array(text), t=np.array([f.t for f in frames]), offsets=offsets, **arrays)
        os.replace(tmp, path)
    except OSError as err:
        print(f"bridgesim: the traffic could not be recorded in {path} ({err}); later runs step SUMO", file=sys.stderr)
        return False
    finally:  # written or not (a stop mid-write included), no temporary file stays
        tmp.unlink(missing_ok=True)
    return True
