"""Where a realisation's traffic frames come from: SUMO, or none.

The pipeline (:func:`bridgesim.studies.realisation.integrate`) reads one
:class:`~bridgesim.traffic.frames.TrafficFrame` per traffic step from a source with ``first()``,
``next(k)``, ``prefetch()`` and ``close()`` and the ``busy_s`` and ``stats`` the runs row
reports: :class:`SumoTraffic` (a libsumo session, stepped in a thread of its own or in
line) or :class:`NoTraffic` (scenario W, or traffic off). :func:`sumo_traffic` starts the
realisation's session; :func:`traffic_thread_wanted` reads ``solver.traffic_thread``.
"""

from __future__ import annotations

import os

from ..traffic.frames import TrafficFrame, empty_frame
from .inputs import RealisationInputs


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
