"""The bridge's structure: either structural model of the default bridge, calibrated,
built into a ModalModel and kept on disk.

Two models of the Great Belt East Bridge's deck and cables share their parameters
(:class:`bridgesim.bridge.greatbelt.DeckCableParameters`) and their elements (:mod:`bridgesim.bridge.fe`):

- ``"cable_dofs"`` (:mod:`bridgesim.bridge.suspension`, the default): the cables move on their
  own, vertically, laterally and longitudinally; docs/structure.md;
- ``"deflection_theory"`` (:mod:`bridgesim.bridge.greatbelt`): the cables tied to the deck by
  inextensible hangers (linearised deflection theory).

Each is a :class:`StructuralModel`: it assembles one field (vertical, lateral, torsional)
into a :class:`FieldSystem`, solves it, finds the deck stiffness that meets a target
frequency and builds the modes. This module picks the model (:func:`model_of`) and runs
the steps they share: the calibration of the three stiffnesses to
:data:`bridgesim.parameters.TARGET_FREQUENCIES_HZ`, the build with one BLAS thread, and the
on-disk cache. It imports both models; they import neither it nor each other's elements.
"""

from __future__ import annotations

import functools
import json
from dataclasses import asdict, replace
from typing import Protocol, runtime_checkable

import numpy as np
from scipy.linalg import solve

from .. import parameters as P
from . import greatbelt, suspension
from .fe import hermite_dofs, hermite_ops
from .greatbelt import STRUCTURES, DeckCableParameters
from .modal import ModalModel

__all__ = [
    "STIFFNESS_BRACKETS_NM2",
    "STRUCTURES",
    "FieldSystem",
    "StructuralModel",
    "build",
    "build_cached",
    "calibrate",
    "model_of",
    "static_vertical",
]


@runtime_checkable
class FieldSystem(Protocol):
    """One field of a structural model, supports removed: what both models' systems hold.

    Attributes
    ----------
    field : str
        "vertical", "lateral" or "torsional".
    K, M : ndarray
        Stiffness and consistent mass on the free DOFs (SI units of the field's DOFs).
    free : ndarray
        Free DOF indices of the full field vector.
    n_full : int
        Size of the full field vector.
    """

    field: str
    K: np.ndarray
    M: np.ndarray
    free: np.ndarray
    n_full: int


@runtime_checkable
class StructuralModel(Protocol):
    """What a structural model of the default bridge provides (a module's functions)."""

    def assemble_field(self, field: str, par: DeckCableParameters, stiffness: float) -> FieldSystem:
        """One field's system with the deck stiffness ``stiffness`` [N m^2]."""

    def solve_field(self, system: FieldSystem, n_modes: int):
        """The field's lowest ``n_modes`` frequencies [Hz] and shapes."""

    def first_symmetric_frequency(self, field: str, par: DeckCableParameters, stiffness: float) -> float:
        """The field's first symmetric (deck) mode's frequency [Hz]."""

    def calibrate_stiffness(self, field: str, par: DeckCableParameters, target_hz: float, bracket: tuple) -> float:
        """The deck stiffness [N m^2] inside ``bracket`` that meets ``target_hz``."""

    def build_modes(self, par: DeckCableParameters, n_modes: int, zeta: float) -> ModalModel:
        """The calibrated model's lowest ``n_modes`` modes."""


#: The models, by ``DeckCableParameters.structure`` (the scenario's ``bridge.structure``).
MODELS = {"cable_dofs": suspension, "deflection_theory": greatbelt}
assert tuple(sorted(MODELS)) == tuple(sorted(STRUCTURES))

#: Brackets for the calibrated stiffnesses [N m^2]: from far below to far above any
#: steel box girder of this size.
STIFFNESS_BRACKETS_NM2 = {"vertical": (1e8, 1e14), "lateral": (1e10, 1e16), "torsional": (1e8, 1e14)}


def model_of(structure: str) -> StructuralModel:
    """The structural model named ``structure`` (one of :data:`STRUCTURES`)."""
    try:
        return MODELS[structure]
    except KeyError:
        raise ValueError(f"structure {structure!r}: use one of {STRUCTURES}") from None


@functools.lru_cache(maxsize=16)
def calibrate(par: DeckCableParameters) -> DeckCableParameters:
    """Fill in the stiffnesses left ``None`` so that the targets are met (each model's own solver, :func:`model_of`).

    Parameters
    ----------
    par : DeckCableParameters

    Returns
    -------
    DeckCableParameters
        With EI_vertical, GJ and EI_lateral [N m^2] set.

    Raises
    ------
    ValueError
        A target that no stiffness in the bracket can reach.

    Notes
    -----
    Solved with one BLAS thread, as :func:`build`: the eigensolvers' round-off depends on
    the thread count, and this result is cached, so a calibration made with two threads
    (a direct call) would otherwise give a later :func:`build` of the same parameters
    stiffnesses 1e-9 apart from a build in a fresh process.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _calibrate(par)


def _calibrate(par: DeckCableParameters) -> DeckCableParameters:
    """:func:`calibrate`'s work."""
    names = {"vertical": "EI_vertical", "torsional": "GJ", "lateral": "EI_lateral"}
    model = model_of(par.structure)
    out = par
    for field, target in zip(("vertical", "torsional", "lateral"), par.targets_hz):
        if getattr(par, names[field]) is not None:
            continue
        stiffness = model.calibrate_stiffness(field, par, target, STIFFNESS_BRACKETS_NM2[field])
        out = replace(out, **{names[field]: stiffness})
    return out


def build(
    par: DeckCableParameters | None = None, n_modes: int = P.N_MODES, zeta: float = P.STRUCTURAL_DAMPING
) -> ModalModel:
    """Build the calibrated deck-and-cable model and return its lowest ``n_modes`` modes.

    Parameters
    ----------
    par : DeckCableParameters, optional
        Default: the Great Belt East Bridge.
    n_modes : int
        Number of modes kept, all fields merged by frequency.
    zeta : float
        Damping ratio of every mode [-].

    Returns
    -------
    ModalModel
        Stations at the FE nodes; each mode's largest component positive.

    Notes
    -----
    Built with one BLAS thread: the eigensolvers' round-off depends on the thread count,
    and a model built with two threads differs from one built with one by about 1e-9 in
    the results it gives, so a machine's core count (and whether a caller had limited the
    threads) would otherwise decide the numbers of every run that uses the model.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _build(par, n_modes, zeta)


def _build(par, n_modes: int, zeta: float) -> ModalModel:
    """:func:`build`'s work, with the BLAS threads as the caller left them."""
    par = calibrate(par or DeckCableParameters())
    return model_of(par.structure).build_modes(par, n_modes, zeta)


def static_vertical(par: DeckCableParameters, load_fn) -> tuple[np.ndarray, np.ndarray]:
    """Direct FE static solution of the vertical field under a distributed load q(x) [N/m].

    Parameters
    ----------
    par : DeckCableParameters
    load_fn : callable
        q(x [m]) -> distributed load [N/m], up +.

    Returns
    -------
    deflection : ndarray
        Nodal deflections (up +) [m].
    load : ndarray
        Consistent load vector, full vertical DOFs [N, N m].
    """
    if par.structure != "deflection_theory":
        raise ValueError("static_vertical solves the deflection-theory model: give structure='deflection_theory'")
    par = calibrate(par)
    system = greatbelt.assemble_field("vertical", par, par.EI_vertical)
    x, _ = par.nodes()
    ops = hermite_ops(x)
    n, _, _, xq, wq = ops
    fe = np.einsum("ieq,eq->ei", n, load_fn(xq) * wq)
    F = np.zeros(system.n_full)
    np.add.at(F, hermite_dofs(x.size - 1), fe)
    u = np.zeros(system.n_full)
    u[system.free] = solve(system.K, F[system.free], assume_a="pos")
    return u[0::2], F


def build_cached(
    n_modes: int = P.N_MODES, zeta: float = P.STRUCTURAL_DAMPING, cache_dir=None, **structure
) -> ModalModel:
    """:func:`build` with the default parameters, kept on disk once built (2.4 s saved a
    run for the deflection theory, ~10 s for the cable model).

    ``structure`` overrides :class:`DeckCableParameters` fields (the scenario's
    ``bridge.structure``, ``pylon_vertical_bearing``, ``longitudinal_buffers``).

    The file is keyed by a hash of the inputs that decide the result: this module's, the
    cable model's, the modal module's and the parameters' sources, numpy's and scipy's
    versions, the mode count, damping and overrides. It lives beside the numba cache
    (``~/.cache/bridgesim/models``, or ``cache_dir``), is written atomically, and an
    unreadable file is rebuilt. A cache folder that cannot be written (a read-only home) is
    only read: a model missing from it is built for this call and not kept.
    """
    import os
    import tempfile
    from pathlib import Path

    import scipy

    from .. import parameters as params_module
    from ..cache import check_locations, digest, source_digest, user_cache_dir, writable
    from . import fe, modal, suspension

    if cache_dir is None:
        check_locations()  # XDG_CACHE_HOME named if its folder cannot be used
    par = DeckCableParameters(**structure)
    key = digest(
        source_digest(
            (__file__, greatbelt.__file__, suspension.__file__, fe.__file__, modal.__file__, params_module.__file__)
        ),
        np.__version__,
        scipy.__version__,
        int(n_modes),
        float(zeta),
        # the resolved parameters, not the overrides as given: one file per model
        json.dumps(asdict(par), sort_keys=True, default=list),
    )
    path = Path(cache_dir or user_cache_dir("models")) / f"greatbelt-{int(n_modes)}-{key[:16]}.parquet"
    if path.is_file():
        try:
            return modal.load(path)
        except modal.ModalModelError:
            pass  # damaged: rebuild and overwrite
    model = build(par, n_modes=n_modes, zeta=zeta)
    if not writable(path.parent):
        return model  # a read-only cache (bridgesim.cache.check_locations): read, never written
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.stem, suffix=".parquet", dir=path.parent)
    os.close(fd)
    try:
        modal.save(model, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return model
