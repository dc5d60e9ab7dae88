"""The memory a run will need, estimated from its plan before anything is allocated.

:func:`estimate` adds up the allocations of one realisation that grow with its inputs,
each from the figures that decide its size (no array is made):

- the turbulence record (W and WT, and T with the wind-responsive operation): the
  records of the generated components, (points, samples) float64 each, and beside the
  last component its synthesis (bridgesim.bridge.turbulence.generate: the phases and the AR(1)
  weights, (points, samples/2) float64 each, the one-sided spectrum, complex, and the
  inverse FFT's output); with ``turbulence.segment_s > 0`` the same for one segment, and
  the previous segment's tails; the Cholesky synthesis adds its (chunk, points, points)
  coherence, cross-spectrum and factor;
- the vehicle pool's wheel scratch: the road under every wheel at every structural
  substep of a traffic step (bridgesim.solver.kernel.wheel_scratch's ``road``: vehicle slots x
  ``traffic.dt_s / solver.dt_s`` x wheels x 2, float64), made for every run, and the
  pool's other per-slot arrays (measured from a one-slot pool);
- the road surface (ISO 8608 heights and slopes on every wheel line, with its synthesis'
  phases and spectrum);
- the modal model (its arrays, which the run copies into contiguous projections);
- the recorders' buffers (each Parquet table buffers at most
  bridgesim.results.tables.ROW_GROUP_BYTES);
- the process itself (:data:`PROCESS_BASELINE_BYTES`).

Work arrays freed before the run starts (the syntheses', the start's) are *transient*: only
the largest of them counts beside the held parts. The wheel scratch is counted whole,
although the pages of vehicle slots never used are not touched (its allocation must still
be granted). What is not counted is small beside these (the per-wind-point and per-station scratch of
the kernel, the frames of the traffic, SUMO's own process). :func:`check` compares the
total with the memory this machine has available and refuses a run that cannot fit,
naming the key that drives its largest part.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .. import parameters as P

__all__ = ["PROCESS_BASELINE_BYTES", "MemoryEstimate", "available_bytes", "check", "estimate", "format_bytes"]

#: The resident memory of a run's process beside the counted parts [B]: the interpreter
#: with numpy, scipy, numba and its kernels, pyarrow and pandas. [M] 0.3 GiB: for
#: tests/data/tiny.toml (WT, 600 s) the process's peak (VmHWM) after building the run was
#: 0.41 GiB, of which the counted parts' peak under tracemalloc was 0.15 GiB; rounded up.
#: A floor for what the machine must have, not a safety factor.
PROCESS_BASELINE_BYTES = int(0.3 * 2**30)

#: complex (frequencies, modes, wind points) arrays of the stationary start's chunk at
#: once [-]. [M] 3: tiny.toml's start (30 modes, 65 points, 3400 frequencies) peaked at
#: 145 MiB under tracemalloc, 47 MiB of it the spectral matrix, the rest 3 such arrays.
START_CHUNK_ARRAYS = 3

#: Parquet tables a realisation writes at once (bridgesim.studies.recorders.parquet_recorders:
#: modal, stations, envelopes, vehicles, vehicle and wheel summaries, traffic events) [-]
RECORDED_TABLES = 7


@dataclass(frozen=True)
class Part:
    """One counted allocation: ``name``, ``nbytes`` [B], what decides it (``detail``);
    ``transient`` when it is freed before the run starts (a synthesis' work arrays), so
    that only the largest transient part counts beside the held ones."""

    name: str
    nbytes: float
    detail: str
    transient: bool = False


@dataclass(frozen=True)
class MemoryEstimate:
    """The parts of :func:`estimate`, largest first, and their total [B]."""

    parts: tuple

    @property
    def allocations(self) -> float:
        """The peak of the counted allocations [B]: every held part and the largest transient."""
        held = sum(p.nbytes for p in self.parts if not p.transient)
        return float(held + max((p.nbytes for p in self.parts if p.transient), default=0.0))

    @property
    def total(self) -> float:
        """:attr:`allocations` and the process itself (:data:`PROCESS_BASELINE_BYTES`) [B]."""
        return self.allocations + PROCESS_BASELINE_BYTES

    @property
    def largest(self) -> Part:
        return self.parts[0]


def format_bytes(n: float) -> str:
    """``3.7 TiB``, ``24 GiB``, ``512 MiB``: binary units, two significant figures."""
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            value = n / size
            return f"{value:.1f} {unit}" if value < 10 else f"{value:.0f} {unit}"
    return f"{n:.0f} B"


def _wind_samples(scenario) -> int:
    """Samples of the whole turbulence record (bridgesim.studies.inputs.wind_record)."""
    tb = scenario.turbulence
    n = int(np.ceil((scenario.solver.run_up_s + scenario.duration_s) / tb.dt_s)) + 2
    return n + n % 2


def _synthesis_bytes(n_points: int, n_samples: int, method: str) -> float:
    """Work arrays of :func:`bridgesim.bridge.turbulence.generate` beside its records [B], for the
    component synthesised last: its phases and AR(1) weights (4 B per point and sample
    each: float64 over half the samples) and its one-sided spectrum (8 B: complex over
    half); its inverse FFT's output is its record (held)."""
    pn = float(n_points) * n_samples
    work = (4 + 4 + 8) * pn
    if method == "cholesky":
        work += 256 * n_points * n_points * (8 + 8 + 8)  # a chunk's coherence, cross-spectrum, factor
    return work


def _start_bytes(pl, n_points: int) -> float:
    """Peak of the stationary start's covariance (bridgesim.bridge.buffeting.modal_covariance) [B]:
    the (frequencies, modes, modes) spectral matrix, complex, and a chunk's arrays:
    :data:`START_CHUNK_ARRAYS` complex (frequencies, modes, wind points) ones and four
    complex (frequencies, modes, modes) ones (the impedance, its inverse, two products)."""
    from ..bridge.buffeting import SPECTRA_CHUNK_ELEMENTS, START_GRID, START_MAX_WIND_POINTS, frequency_grid

    nm, nw = pl.model.n_modes, min(n_points, START_MAX_WIND_POINTS)
    n_f = frequency_grid(pl.model, **START_GRID).size
    step = min(max(16, SPECTRA_CHUNK_ELEMENTS // (nm * nw)), n_f)
    return 16.0 * (n_f * nm * nm + START_CHUNK_ARRAYS * step * nm * nw + 4 * step * nm * nm)


def estimate(pl) -> MemoryEstimate:
    """The largest allocations of the run of a plan (bridgesim.studies.inputs.Plan); see the
    module docstring for what is counted."""
    from ..solver.kernel import NDOF_MAX, NWHEEL_MAX
    from ..vehicles.comfort import N_SECTIONS

    sc = pl.scenario
    parts = []
    tb = sc.turbulence
    components = 3 if sc.mechanisms.vehicle_aerodynamics else 2
    wind_for_operation = pl.has_traffic and sc.operation.wind_responsive
    if pl.has_wind or wind_for_operation:
        n = _wind_samples(sc)
        if tb.segment_s > 0:
            from ..bridge.turbulence import window_margin

            m = window_margin(sc.traffic.dt_s, tb.dt_s)
            length = tb.segment_samples + m + tb.overlap_samples
            length += length % 2
            tails = m + tb.overlap_samples  # the previous segment's samples kept for the fade
            what = f"{tb.n_points} points x {length:.3g} samples x {components} components"
            parts.append(Part("turbulence segment", 8.0 * tb.n_points * (length + tails) * components, what))
            parts.append(Part("turbulence synthesis", _synthesis_bytes(tb.n_points, length, tb.method), what, True))
            if wind_for_operation:  # the anemometer's point over the whole record
                parts.append(Part("anemometer record", 16.0 * n, f"{n:.3g} samples"))
        else:
            what = f"{tb.n_points} points x {n:.3g} samples x {components} components"
            parts.append(Part("turbulence record", 8.0 * tb.n_points * n * components, what))
            parts.append(Part("turbulence synthesis", _synthesis_bytes(tb.n_points, n, tb.method), what, True))
    if pl.has_wind and sc.solver.start == "stationary":
        parts.append(Part("stationary start", _start_bytes(pl, tb.n_points), f"{pl.model.n_modes} modes", True))
    n_sub = max(int(round(sc.traffic.dt_s / sc.solver.dt_s)), 1)
    capacity = sc.solver.vehicle_capacity
    parts.append(
        Part(
            "wheel scratch",
            8.0 * capacity * n_sub * NWHEEL_MAX * 2,
            f"{capacity} vehicle slots x {n_sub:.3g} substeps per traffic step x {NWHEEL_MAX} wheels",
        )
    )
    # the pool's per-slot arrays and the other per-wheel scratch (float64 or int64 each):
    # coupling.Fleet's and kernel.wheel_scratch's, counted from their shapes
    per_slot = 8 * (
        3 * NWHEEL_MAX * NWHEEL_MAX  # Zw (and the LCP's two)
        + 3 * NDOF_MAX * NDOF_MAX  # PT, RT, M
        + 2 * NWHEEL_MAX * NDOF_MAX  # AwT and the predictor
        + 10 * NDOF_MAX  # cg, g, u, ud, ua, upred and aero_AG's four columns
        + 30 * NWHEEL_MAX  # the per-wheel rows, wb's 11 among them
        + 4 * N_SECTIONS
        + 30
    )
    parts.append(Part("vehicle pool", float(per_slot * capacity), f"{capacity} vehicle slots"))
    if pl.has_traffic and sc.road.enabled:
        from ..vehicles.roughness import default_track_lines

        margin = sc.traffic.entry_margin_m + 30.0
        n_x = (P.DECK_LENGTH_M + 2 * margin) / sc.road.dx_m
        lines = default_track_lines().size
        what = f"{lines} wheel lines x {n_x:.3g} samples"
        parts.append(Part("road surface", (8 + 8) * lines * n_x, what))  # heights, slopes
        parts.append(Part("road synthesis", (8 + 16) * lines * n_x, what, True))  # phases, spectrum
    model = pl.model
    model_bytes = sum(v.nbytes for v in vars(model).values() if isinstance(v, np.ndarray))
    parts.append(Part("modal model", float(model_bytes), f"{model.n_modes} modes"))
    from ..results.tables import ROW_GROUP_BYTES

    parts.append(Part("recorders' buffers", float(RECORDED_TABLES * ROW_GROUP_BYTES), f"{RECORDED_TABLES} tables"))
    return MemoryEstimate(tuple(sorted(parts, key=lambda p: -p.nbytes)))


def _cgroup_free() -> float | None:
    """What the cgroup (v2) limit leaves this process's group [B], None without a limit."""
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limit = f.read().strip()
        if limit == "max":
            return None
        with open("/sys/fs/cgroup/memory.current") as f:
            return float(int(limit) - int(f.read().strip()))
    except (OSError, ValueError):
        return None


def available_bytes() -> float | None:
    """Memory available to a new allocation [B]: ``MemAvailable`` of /proc/meminfo (else
    the free physical pages), within a cgroup's limit; None when unknown."""
    free = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    free = float(line.split()[1]) * 1024
                    break
    except OSError:
        pass
    if free is None:
        try:
            free = float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            return None
    group = _cgroup_free()
    return min(free, group) if group is not None else free


def _advice(pl, est: MemoryEstimate, budget: float) -> tuple[str, str]:
    """The key that drives the largest part, its value, and what to give instead."""
    sc = pl.scenario
    big = est.largest
    others = est.total - big.nbytes
    room = max(budget - others, 1.0)  # what the largest part may take
    if big.name == "wheel scratch":
        from ..solver.kernel import NWHEEL_MAX

        dt_min = sc.traffic.dt_s * 8.0 * sc.solver.vehicle_capacity * NWHEEL_MAX * 2 / room
        return (
            f"solver.dt_s = {sc.solver.dt_s:g} s",
            f"allowed solver.dt_s >= {dt_min:.2g} s (traffic.dt_s / solver.dt_s a whole number), or a smaller "
            f"solver.vehicle_capacity (now {sc.solver.vehicle_capacity})",
        )
    tb = sc.turbulence
    if big.name in ("turbulence record", "turbulence synthesis") and tb.segment_s == 0:
        record = next(p for p in est.parts if p.name == "turbulence record")
        synthesis = next(p for p in est.parts if p.name == "turbulence synthesis")
        others -= record.nbytes if big is synthesis else synthesis.nbytes
        per_s = (record.nbytes + synthesis.nbytes) / (_wind_samples(sc) * tb.dt_s)  # bytes per recorded second
        longest = max(budget - others, 0.0) / per_s - sc.solver.run_up_s
        return (
            f"duration_s = {sc.duration_s:g} s with turbulence.n_points = {tb.n_points}, "
            f"turbulence.dt_s = {tb.dt_s:g} s",
            f"allowed duration_s <= {max(longest, 0.0):.3g} s with these, or turbulence.segment_s > 0 (the record "
            "made segment by segment: memory independent of the duration), fewer turbulence.n_points or a larger "
            "turbulence.dt_s",
        )
    if big.name in ("turbulence segment", "turbulence synthesis"):
        return (
            f"turbulence.segment_s = {tb.segment_s:g} s with turbulence.n_points = {tb.n_points}",
            "give a shorter turbulence.segment_s, fewer turbulence.n_points or a larger turbulence.dt_s",
        )
    if big.name in ("road surface", "road synthesis"):
        return (f"road.dx_m = {sc.road.dx_m:g} m", "give a larger road.dx_m")
    if big.name == "vehicle pool":
        return (
            f"solver.vehicle_capacity = {sc.solver.vehicle_capacity}",
            "give a smaller solver.vehicle_capacity (the pool grows by itself when more vehicles come)",
        )
    return (f"bridge.n_modes = {sc.bridge.n_modes}", "give fewer bridge.n_modes")


def check(pl, available: float | None = None) -> MemoryEstimate:
    """Refuse (ScenarioError) the run of a plan whose :func:`estimate` exceeds the memory
    available (:func:`available_bytes`, or ``available``); return the estimate."""
    from ..config import ScenarioError

    est = estimate(pl)
    budget = available_bytes() if available is None else available
    if budget is not None and est.total > budget:
        key, what = _advice(pl, est, budget)
        big = est.largest
        raise ScenarioError(
            f"{key}: this run needs about {format_bytes(est.total)} ({big.name}: {big.detail}, "
            f"{format_bytes(big.nbytes)}), more than the {format_bytes(budget)} this machine has available; {what}"
        )
    return est
