"""Modal model of a bridge deck: frequencies, damping and mass-normalised mode shapes.

A :class:`ModalModel` is what the coupled solver sees of the structure. It holds, at deck
stations ``x`` (one row per station), the vertical ``h``, lateral ``p`` and torsional
``alpha`` components of every mode, with the slopes ``dh/dx`` and ``dp/dx`` when they are
known (they are the rotational degrees of freedom of the Hermite beam elements that
:mod:`bridgesim.bridge.greatbelt` uses). Between stations, ``h`` and ``p`` are interpolated with
the same cubic Hermite polynomials as the beam elements and ``alpha`` linearly, as the
torsion elements; so interpolating a model bridgesim built reproduces its finite-element
field exactly. For an imported model without slopes, slopes are taken from a not-a-knot
cubic spline through the station values.

Normalisation (docs/architecture.md, section 4): for every mode j,
``integral (m h_j^2 + m p_j^2 + I alpha_j^2) dx = 1`` with this interpolation, so the modal
mass matrix is the identity. A model whose modes also move what the stations do not show
(cables swinging on their own, the deck's longitudinal motion; a full FE model's modes
normalised over all its DOFs) gives that part as ``hidden_mass`` (modes x modes, the
generalised mass outside the deck's h, p and alpha): the deck's integral plus
``hidden_mass`` is the identity. Without it (the default) the contract is as above.

File format (:func:`save` / :func:`load`): one row per station, columns ``x`` [m], ``m``
[kg/m], ``I`` [kg m^2/m], then per mode NN (01, 02, ...) ``h_NN``, ``p_NN``, ``a_NN`` and
optionally ``dh_NN``, ``dp_NN``; units of a mass-normalised shape (1/sqrt(kg) for h and p,
rad/sqrt(kg m^2) for alpha, 1/(sqrt(kg) m) for the slopes, so that with modal coordinates
in sqrt(kg) m the deck motion is in m and rad). Per-mode data (``f_hz``, ``zeta``, and optional ``kind``,
``symmetry``) go in the Parquet file's key-value metadata under ``bridgesim.modes`` (JSON),
or, for CSV, in a sidecar file ``<stem>.modes.csv`` with columns mode, f_hz, zeta[, kind,
symmetry]. An optional ``hidden_mass`` matrix goes in the ``bridgesim.hidden_mass``
metadata (JSON) or the sidecar ``<stem>.hidden_mass.csv`` (modes rows of modes values).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

#: Gauss-Legendre points per interval used for the modal-mass integral; 4 points integrate
#: the degree-6 product of two cubic Hermite shapes exactly.
_GAUSS_POINTS = 4
MODE_KINDS = ("vertical", "lateral", "torsional")


class ModalModelError(ValueError):
    """A modal model or modal file that cannot be used; the message names the problem."""


def hermite_basis(xi: np.ndarray, length: np.ndarray):
    """Cubic Hermite shape functions and their x-derivatives on an interval.

    Parameters
    ----------
    xi : array_like
        Position in the interval as a fraction of its length [-], 0 to 1.
    length : array_like
        Interval length [m] (broadcast with ``xi``).

    Returns
    -------
    N : ndarray
        (4, ...) weights of the end values and slopes (w0, theta0, w1, theta1) [-, m, -, m].
    dN : ndarray
        (4, ...) their x-derivatives [1/m, -, 1/m, -].

    Examples
    --------
    >>> n, dn = hermite_basis(0.5, 2.0)
    >>> n.tolist(), dn.tolist()
    ([0.5, 0.25, 0.5, -0.25], [-0.75, -0.25, 0.75, -0.25])
    """
    xi, length = np.broadcast_arrays(np.asarray(xi, dtype=float), np.asarray(length, dtype=float))
    xi2, xi3 = xi * xi, xi * xi * xi
    n = np.array([1 - 3 * xi2 + 2 * xi3, (xi - 2 * xi2 + xi3) * length, 3 * xi2 - 2 * xi3, (xi3 - xi2) * length])
    dn = np.array([(-6 * xi + 6 * xi2) / length, 1 - 4 * xi + 3 * xi2, (6 * xi - 6 * xi2) / length, 3 * xi2 - 2 * xi])
    return n, dn


@dataclass
class ModalModel:
    """Modes of the deck at stations.

    Parameters
    ----------
    x : ndarray
        (Ns,) station positions along the deck [m], strictly increasing.
    f_hz : ndarray
        (Nm,) natural frequencies [Hz], positive.
    zeta : ndarray
        (Nm,) damping ratios [-], in [0, 1).
    h, p, alpha : ndarray
        (Ns, Nm) mass-normalised vertical [1/sqrt(kg)], lateral [1/sqrt(kg)] and
        torsional [rad/sqrt(kg m^2)] shape values (axes and signs: docs/architecture.md,
        section 4).
    m : ndarray
        (Ns,) mass per unit length [kg/m].
    I : ndarray
        (Ns,) mass moment of inertia per unit length [kg m^2/m].
    dh, dp : ndarray or None
        (Ns, Nm) x-slopes of h and p [1/(sqrt(kg) m)]; from a not-a-knot cubic spline
        through the station values when not given.
    kind, symmetry : tuple of str
        Per-mode labels (vertical / lateral / torsional; symmetric / antisymmetric),
        computed when not given.
    meta : dict
        Free-form provenance (source, parameters).
    hidden_mass : ndarray or None
        (Nm, Nm) generalised mass of the motion the stations do not show (cables, the
        deck's longitudinal motion) [-]; the deck's modal mass plus it is the identity.

    Raises
    ------
    ModalModelError
        Shapes that do not match, stations not increasing, non-finite values,
        non-positive frequencies, masses or inertias, damping outside [0, 1).
    """

    x: np.ndarray
    f_hz: np.ndarray
    zeta: np.ndarray
    h: np.ndarray
    p: np.ndarray
    alpha: np.ndarray
    m: np.ndarray
    I: np.ndarray
    dh: np.ndarray | None = None
    dp: np.ndarray | None = None
    kind: tuple = ()
    symmetry: tuple = ()
    meta: dict = field(default_factory=dict)
    hidden_mass: np.ndarray | None = None

    def __post_init__(self):
        # the model owns writable, C-ordered copies: arrays read from Parquet are read-only
        # views, and numba compiles (and caches) a separate kernel for every such variant
        self.x = np.array(self.x, dtype=float)
        ns = self.x.size
        self.f_hz = np.atleast_1d(np.array(self.f_hz, dtype=float))
        nm = self.f_hz.size
        self.zeta = np.broadcast_to(np.asarray(self.zeta, dtype=float), (nm,)).copy()
        self.m = np.broadcast_to(np.asarray(self.m, dtype=float), (ns,)).copy()
        self.I = np.broadcast_to(np.asarray(self.I, dtype=float), (ns,)).copy()
        for name in ("h", "p", "alpha", "dh", "dp"):
            value = getattr(self, name)
            if value is None:
                continue
            value = (
                np.array(np.asarray(value, dtype=float).reshape(ns, -1), order="C")
                if np.size(value)
                else np.zeros((ns, nm))
            )
            if value.shape != (ns, nm):
                raise ModalModelError(f"{name} has shape {value.shape}, expected (stations, modes) = {(ns, nm)}")
            setattr(self, name, value)
        if self.hidden_mass is not None:
            self.hidden_mass = np.array(self.hidden_mass, dtype=float)
            if self.hidden_mass.shape != (nm, nm):
                raise ModalModelError(
                    f"hidden_mass has shape {self.hidden_mass.shape}, expected (modes, modes) = {(nm, nm)}"
                )
            if not np.all(np.isfinite(self.hidden_mass)):
                raise ModalModelError("hidden_mass has a non-finite value")
        self._validate()
        if self.dh is None:
            self.dh = _spline_slopes(self.x, self.h)
        if self.dp is None:
            self.dp = _spline_slopes(self.x, self.p)
        if not self.kind:
            self.kind = tuple(self.classify_kind())
        if not self.symmetry:
            self.symmetry = tuple(self.classify_symmetry())

    # -- checks -------------------------------------------------------------------------
    def _validate(self):
        if self.x.ndim != 1 or self.x.size < 2:
            raise ModalModelError("x must hold at least two stations")
        if not np.all(np.isfinite(self.x)):
            i = int(np.flatnonzero(~np.isfinite(self.x))[0])
            raise ModalModelError(f"column 'x' has a non-finite value {self.x[i]} at station {i}")
        if not np.all(np.diff(self.x) > 0):
            bad = int(np.flatnonzero(np.diff(self.x) <= 0)[0])
            raise ModalModelError(
                f"stations must be strictly increasing: x[{bad}]={self.x[bad]} >= x[{bad + 1}]={self.x[bad + 1]}"
            )
        for name in ("m", "I"):
            values = getattr(self, name)
            if not np.all(np.isfinite(values)):
                i = int(np.flatnonzero(~np.isfinite(values))[0])
                raise ModalModelError(f"column {name!r} has a non-finite value {values[i]} at station {i}")
        for name in ("f_hz", "zeta"):
            values = getattr(self, name)
            if not np.all(np.isfinite(values)):
                j = int(np.flatnonzero(~np.isfinite(values))[0])
                raise ModalModelError(f"mode {j + 1}: {name} is {values[j]}, not a finite number")
        for name, column in (("h", "h"), ("p", "p"), ("alpha", "a"), ("dh", "dh"), ("dp", "dp")):
            values = getattr(self, name)
            if values is not None and not np.all(np.isfinite(values)):
                i, j = (int(v) for v in np.argwhere(~np.isfinite(values))[0])
                raise ModalModelError(
                    f"mode {j + 1}: column {column}_{j + 1:02d} has a non-finite value {values[i, j]} at station {i} "
                    f"(x = {self.x[i]:g} m)"
                )
        if np.any(self.f_hz <= 0):
            j = int(np.flatnonzero(self.f_hz <= 0)[0])
            raise ModalModelError(f"mode {j + 1}: f_hz = {self.f_hz[j]:g} Hz; natural frequencies must be > 0")
        if np.any(self.zeta < 0) or np.any(self.zeta >= 1):
            j = int(np.flatnonzero((self.zeta < 0) | (self.zeta >= 1))[0])
            raise ModalModelError(f"mode {j + 1}: zeta = {self.zeta[j]:g}; damping ratios must lie in [0, 1)")
        for name in ("m", "I"):
            values = getattr(self, name)
            if np.any(values <= 0):
                i = int(np.flatnonzero(values <= 0)[0])
                raise ModalModelError(
                    f"column {name!r} is {values[i]:g} at station {i} (x = {self.x[i]:g} m); "
                    "mass m and inertia I per unit length must be > 0"
                )

    @property
    def n_modes(self) -> int:
        """Number of modes Nm."""
        return self.f_hz.size

    @property
    def omega(self) -> np.ndarray:
        """Circular natural frequencies 2 pi f [rad/s]."""
        return 2 * np.pi * self.f_hz

    # -- interpolation ------------------------------------------------------------------
    def _locate(self, xq):
        xq = np.asarray(xq, dtype=float)
        if np.any(xq < self.x[0] - 1e-9) or np.any(xq > self.x[-1] + 1e-9):
            raise ModalModelError(f"x outside the stations [{self.x[0]}, {self.x[-1]}]")
        k = np.clip(np.searchsorted(self.x, xq, side="right") - 1, 0, self.x.size - 2)
        length = self.x[k + 1] - self.x[k]
        xi = (xq - self.x[k]) / length
        return k, xi, length

    def _hermite(self, values, slopes, xq, derivative=False):
        k, xi, length = self._locate(xq)
        n, dn = hermite_basis(xi, length)
        b = dn if derivative else n
        return (
            b[0][:, None] * values[k]
            + b[1][:, None] * slopes[k]
            + b[2][:, None] * values[k + 1]
            + b[3][:, None] * slopes[k + 1]
        )

    def _linear(self, values, xq, derivative=False):
        k, xi, length = self._locate(xq)
        if derivative:
            return (values[k + 1] - values[k]) / length[:, None]
        return (1 - xi)[:, None] * values[k] + xi[:, None] * values[k + 1]

    def shapes(self, xq):
        """Mode shapes at positions along the deck (Hermite for h and p, linear for alpha).

        Parameters
        ----------
        xq : float or array_like
            Positions [m] within the stations' extent.

        Returns
        -------
        tuple of ndarray
            (h [1/sqrt(kg)], p [1/sqrt(kg)], alpha [rad/sqrt(kg m^2)]), each (len(xq), Nm).

        Raises
        ------
        ModalModelError
            A position outside the stations.
        """
        xq = np.atleast_1d(xq)
        return self._hermite(self.h, self.dh, xq), self._hermite(self.p, self.dp, xq), self._linear(self.alpha, xq)

    def slopes(self, xq):
        """x-derivatives of the mode shapes at positions ``xq`` [m].

        Returns
        -------
        tuple of ndarray
            (dh/dx, dp/dx [1/(sqrt(kg) m)], dalpha/dx [rad/(sqrt(kg) m^2)]), each
            (len(xq), Nm).
        """
        xq = np.atleast_1d(xq)
        return (
            self._hermite(self.h, self.dh, xq, True),
            self._hermite(self.p, self.dp, xq, True),
            self._linear(self.alpha, xq, True),
        )

    def deck_vertical(self, xq, yq, q):
        """Vertical motion of deck points (x, y) for modal coordinates ``q``: h - y*alpha.

        Parameters
        ----------
        xq : array_like
            Positions along the deck [m].
        yq : array_like
            Lateral offsets of the points [m] (+y downwind), one per ``xq``.
        q : ndarray
            Modal coordinates [sqrt(kg) m], (Nm,) or (Nm, Nt).

        Returns
        -------
        ndarray
            Vertical displacement (up +) [m], (len(xq),) or (len(xq), Nt).
        """
        h, _, a = self.shapes(xq)
        yq = np.asarray(yq, dtype=float).reshape(-1, *([1] * (np.ndim(q) > 1)))
        return h @ q - yq * (a @ q)

    # -- integrals ----------------------------------------------------------------------
    def _quadrature(self):
        g, w = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
        length = np.diff(self.x)
        xq = (self.x[:-1, None] + 0.5 * (g[None, :] + 1) * length[:, None]).ravel()
        wq = (0.5 * w[None, :] * length[:, None]).ravel()
        return xq, wq

    def modal_mass_matrix(self) -> np.ndarray:
        """Integral of m h h^T + m p p^T + I alpha alpha^T along the deck (identity if normalised).

        m and I are interpolated linearly between stations; 4-point Gauss-Legendre
        quadrature per interval (exact for the products of cubic Hermite shapes).

        Returns
        -------
        ndarray
            (Nm, Nm) modal mass matrix [-].
        """
        xq, wq = self._quadrature()
        h, p, a = self.shapes(xq)
        m = np.interp(xq, self.x, self.m)[:, None] * wq[:, None]
        inertia = np.interp(xq, self.x, self.I)[:, None] * wq[:, None]
        deck = h.T @ (m * h) + p.T @ (m * p) + a.T @ (inertia * a)
        return deck if self.hidden_mass is None else deck + self.hidden_mass

    def check_normalisation(self, tol: float = 1e-6) -> float:
        """Largest deviation of the modal mass matrix from identity; raises above ``tol``.

        Parameters
        ----------
        tol : float
            Largest accepted deviation [-].

        Returns
        -------
        float
            The deviation [-].

        Raises
        ------
        ModalModelError
            The deviation exceeds ``tol``.
        """
        dev = float(np.max(np.abs(self.modal_mass_matrix() - np.eye(self.n_modes))))
        if dev > tol:
            raise ModalModelError(
                f"mode shapes are not mass-normalised: modal mass matrix deviates from identity by {dev:.3g} "
                f"(tolerance {tol:g}); load with renormalise=True to rescale each mode"
            )
        return dev

    def renormalised(self) -> ModalModel:
        """A copy with each mode scaled to unit modal mass (shapes and slopes alike).

        Returns
        -------
        ModalModel
        """
        scale = 1.0 / np.sqrt(np.diag(self.modal_mass_matrix()))
        hidden = None if self.hidden_mass is None else self.hidden_mass * np.outer(scale, scale)
        return replace(
            self,
            h=self.h * scale,
            p=self.p * scale,
            alpha=self.alpha * scale,
            dh=self.dh * scale,
            dp=self.dp * scale,
            hidden_mass=hidden,
        )

    def energy_fractions(self) -> np.ndarray:
        """Share of each mode's modal mass in h, p and alpha.

        Returns
        -------
        ndarray
            (Nm, 3) fractions [-], each row summing to 1.
        """
        xq, wq = self._quadrature()
        h, p, a = self.shapes(xq)
        m = np.interp(xq, self.x, self.m) * wq
        inertia = np.interp(xq, self.x, self.I) * wq
        e = np.stack([m @ h**2, m @ p**2, inertia @ a**2], axis=1)
        return e / e.sum(axis=1, keepdims=True)

    def classify_kind(self) -> list[str]:
        """Per mode: "vertical", "lateral" or "torsional", whichever holds most modal mass."""
        return [MODE_KINDS[i] for i in np.argmax(self.energy_fractions(), axis=1)]

    def classify_symmetry(self, centre: float | None = None) -> list[str]:
        """Per mode: "symmetric" or "antisymmetric" about ``centre``.

        Parameters
        ----------
        centre : float, optional
            Position of the symmetry plane [m]; default the middle of the stations.

        Returns
        -------
        list of str
        """
        centre = 0.5 * (self.x[0] + self.x[-1]) if centre is None else centre
        xs = np.linspace(self.x[0], self.x[-1], 401)
        xm = np.clip(2 * centre - xs, self.x[0], self.x[-1])
        out = []
        a, b = self.shapes(xs), self.shapes(xm)
        for j in range(self.n_modes):
            va = np.concatenate([c[:, j] for c in a])
            vb = np.concatenate([c[:, j] for c in b])
            out.append("symmetric" if np.linalg.norm(va - vb) < np.linalg.norm(va + vb) else "antisymmetric")
        return out

    def table(self) -> list[dict]:
        """The modal table: one dict per mode with mode (1-based), f_hz [Hz], kind,
        symmetry and zeta [-]."""
        return [
            dict(
                mode=j + 1,
                f_hz=float(self.f_hz[j]),
                kind=self.kind[j],
                symmetry=self.symmetry[j],
                zeta=float(self.zeta[j]),
            )
            for j in range(self.n_modes)
        ]

    def subset(self, n_modes: int) -> ModalModel:
        """The first ``n_modes`` modes, as a new model (stations, masses, meta kept)."""
        s = slice(0, n_modes)
        return ModalModel(
            self.x,
            self.f_hz[s],
            self.zeta[s],
            self.h[:, s],
            self.p[:, s],
            self.alpha[:, s],
            self.m,
            self.I,
            self.dh[:, s],
            self.dp[:, s],
            self.kind[s],
            self.symmetry[s],
            {k: (v[s] if k == "energy_shares" else v) for k, v in self.meta.items()},
            None if self.hidden_mass is None else self.hidden_mass[s, s],
        )


def _spline_slopes(x, values):
    from scipy.interpolate import CubicSpline

    if x.size < 4:
        return np.gradient(values, x, axis=0)
    return CubicSpline(x, values, axis=0, bc_type="not-a-knot")(x, 1)


# ---------------------------------------------------------------------------------------
# I/O
# ---------------------------------------------------------------------------------------
def _columns(model: ModalModel) -> dict:
    cols = {"x": model.x, "m": model.m, "I": model.I}
    for j in range(model.n_modes):
        tag = f"{j + 1:02d}"
        cols[f"h_{tag}"] = model.h[:, j]
        cols[f"dh_{tag}"] = model.dh[:, j]
        cols[f"p_{tag}"] = model.p[:, j]
        cols[f"dp_{tag}"] = model.dp[:, j]
        cols[f"a_{tag}"] = model.alpha[:, j]
    return cols


def save(model: ModalModel, path: str | Path) -> Path:
    """Write a modal model to Parquet (``.parquet``) or CSV (``.csv`` plus sidecar).

    The layout is the module docstring's file format; values are written at full
    precision, so :func:`load` gives the same model back.

    Parameters
    ----------
    model : ModalModel
    path : str or Path
        Target file; its suffix chooses the format.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ModalModelError
        A suffix other than ``.parquet`` or ``.csv``.
    """
    import pandas as pd

    path = Path(path)
    if path.suffix not in (".csv", ".parquet"):
        raise ModalModelError(f"{path}: unknown modal file type {path.suffix!r} (use .parquet or .csv)")
    frame = pd.DataFrame(_columns(model))
    modes = pd.DataFrame(model.table())
    if path.suffix == ".csv":
        frame.to_csv(path, index=False, float_format="%.17g")
        modes.to_csv(path.with_suffix(".modes.csv"), index=False, float_format="%.17g")
        hidden = path.with_suffix(".hidden_mass.csv")
        if model.hidden_mass is not None:
            np.savetxt(hidden, model.hidden_mass, delimiter=",", fmt="%.17g")
        elif hidden.exists():
            hidden.unlink()  # a stale sidecar of an earlier model would be read with this one
        return path
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"bridgesim.modes"] = json.dumps(model.table()).encode()
    meta[b"bridgesim.meta"] = json.dumps(model.meta, default=str).encode()
    if model.hidden_mass is not None:
        meta[b"bridgesim.hidden_mass"] = json.dumps(model.hidden_mass.tolist()).encode()
    pq.write_table(table.replace_schema_metadata(meta), path)
    return path


def load(path: str | Path, renormalise: bool = False, tol: float = 1e-6) -> ModalModel:
    """Read a modal model written by :func:`save` or by any FE program in the same layout.

    Validates: required columns, matching mode columns, monotone stations, finite values,
    positive frequencies, unit modal mass (to ``tol``; or rescale with ``renormalise``).

    Parameters
    ----------
    path : str or Path
        ``.parquet`` (per-mode data in the ``bridgesim.modes`` metadata) or ``.csv``
        (per-mode data in ``<stem>.modes.csv``).
    renormalise : bool
        Rescale each mode to unit modal mass instead of checking it.
    tol : float
        Largest accepted deviation of the modal mass matrix from identity [-].

    Returns
    -------
    ModalModel

    Raises
    ------
    ModalModelError
        Any of the checks fails; the message names the file and the problem.
    """

    path = Path(path)
    if not path.is_file():
        raise ModalModelError(f"{path}: modal file not found")
    meta, hidden = {}, None
    if path.suffix == ".csv":
        frame = _read_csv(path)
        side = path.with_suffix(".modes.csv")
        if not side.is_file():
            raise ModalModelError(f"{path}: the per-mode sidecar {side.name} (mode, f_hz, zeta) is missing")
        modes = _read_csv(side).to_dict("records")
        hidden_file = path.with_suffix(".hidden_mass.csv")
        if hidden_file.is_file():
            try:
                hidden = np.loadtxt(hidden_file, delimiter=",", ndmin=2)
            except ValueError as err:
                raise ModalModelError(f"{hidden_file}: not a matrix of numbers ({err})") from None
    elif path.suffix == ".parquet":
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path)
        except Exception as err:  # pyarrow raises several types for a damaged file
            raise ModalModelError(f"{path}: not a readable Parquet file ({err})") from None
        kv = table.schema.metadata or {}
        if b"bridgesim.modes" not in kv:
            raise ModalModelError(f"{path}: no 'bridgesim.modes' metadata with the per-mode f_hz and zeta")
        modes = json.loads(kv[b"bridgesim.modes"])
        meta = json.loads(kv.get(b"bridgesim.meta", b"{}"))
        if b"bridgesim.hidden_mass" in kv:
            hidden = np.array(json.loads(kv[b"bridgesim.hidden_mass"]), dtype=float)
        frame = table.to_pandas()
    else:
        raise ModalModelError(f"{path}: unknown modal file type {path.suffix!r} (use .parquet or .csv)")
    for col in ("x", "m", "I"):
        if col not in frame:
            raise ModalModelError(f"{path}: missing column {col!r}")
    _check_numeric(path, frame)
    nm = len(modes)
    if nm == 0:
        raise ModalModelError(f"{path}: no modes listed")
    for j, rec in enumerate(modes):
        for key in ("f_hz", "zeta"):
            if key not in rec:
                raise ModalModelError(f"{path}: per-mode table lacks {key!r}")
            value = rec[key]
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ModalModelError(f"{path}: mode {j + 1}: {key} is {value!r}, not a number")

    def block(prefix, required=True):
        names = [f"{prefix}_{j + 1:02d}" for j in range(nm)]
        missing = [n for n in names if n not in frame]
        if missing:
            if required:
                raise ModalModelError(f"{path}: missing mode columns {missing[:4]}{'...' if len(missing) > 4 else ''}")
            return None
        return frame[names].to_numpy(dtype=float)

    extra = sorted(
        c
        for c in frame.columns
        if c.split("_")[0] in ("h", "p", "a", "dh", "dp") and c.split("_")[-1].isdigit() and int(c.split("_")[-1]) > nm
    )
    if extra:
        raise ModalModelError(f"{path}: columns {extra[:4]} refer to modes beyond the {nm} listed")
    try:
        model = ModalModel(
            x=frame["x"].to_numpy(float),
            f_hz=[r["f_hz"] for r in modes],
            zeta=[r["zeta"] for r in modes],
            h=block("h"),
            p=block("p"),
            alpha=block("a"),
            m=frame["m"].to_numpy(float),
            I=frame["I"].to_numpy(float),
            dh=block("dh", False),
            dp=block("dp", False),
            kind=tuple(r["kind"] for r in modes) if all("kind" in r for r in modes) else (),
            symmetry=tuple(r["symmetry"] for r in modes) if all("symmetry" in r for r in modes) else (),
            meta=meta,
            hidden_mass=hidden,
        )
    except ModalModelError as err:
        raise ModalModelError(f"{path}: {err}") from None
    if renormalise:
        return model.renormalised()
    try:
        model.check_normalisation(tol)
    except ModalModelError as err:
        raise ModalModelError(f"{path}: {err}") from None
    return model


def _read_csv(path: Path):
    """pandas.read_csv with its errors as ModalModelError naming the file."""
    import pandas as pd

    try:
        return pd.read_csv(path)
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as err:
        raise ModalModelError(f"{path}: not a readable CSV file ({err})") from None


def _check_numeric(path: Path, frame) -> None:
    """Refuse a station table with a value that is not a number, naming column, row and value."""
    import pandas as pd

    used = [c for c in frame.columns if c in ("x", "m", "I") or str(c).split("_")[0] in ("h", "p", "a", "dh", "dp")]
    for col in used:
        if pd.api.types.is_bool_dtype(frame[col]) or not pd.api.types.is_numeric_dtype(frame[col]):
            parsed = pd.to_numeric(frame[col], errors="coerce")
            bad = parsed.isna() & frame[col].notna()
            if pd.api.types.is_bool_dtype(frame[col]):
                bad = frame[col].notna()
            if bad.any():
                i = int(np.flatnonzero(bad.to_numpy())[0])
                raise ModalModelError(
                    f"{path}: column {col!r} row {i + 1} holds {frame[col].iloc[i]!r}, not a number "
                    "(every station column must be numeric)"
                )


def plot_mode_shapes(model: ModalModel, path: str | Path, n_modes: int = 8) -> Path:
    """PNG of the first mode shapes, one panel per mode, its dominant component drawn.

    Parameters
    ----------
    model : ModalModel
        The modes to draw; each panel shows the component of the mode's ``kind``
        (vertical h, lateral p or torsional alpha) along the deck.
    path : str or Path
        The PNG file to write.
    n_modes : int, optional
        How many modes (the lowest; at most ``model.n_modes``).

    Returns
    -------
    Path
        ``path``. Axes: x from the west anchorage [m]; h and p [1/sqrt(kg)], alpha
        [rad/sqrt(kg m^2)] (mass-normalised shapes).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, min(int(n_modes), model.n_modes))
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.6 * n), sharex=True, constrained_layout=True)
    axes = np.atleast_1d(axes)
    xs = np.linspace(model.x[0], model.x[-1], 1200)
    h, p, a = model.shapes(xs)
    components = {
        "vertical": (h, "h [1/sqrt(kg)]"),
        "lateral": (p, "p [1/sqrt(kg)]"),
        "torsional": (a, "alpha [rad/sqrt(kg m^2)]"),
    }
    for j, ax in enumerate(axes):
        values, label = components[model.kind[j]]
        ax.plot(xs, values[:, j], lw=1.2)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.set_ylabel(label, fontsize=7)
        ax.set_title(
            f"mode {j + 1}: {model.f_hz[j]:.4f} Hz, {model.kind[j]}, {model.symmetry[j]}", fontsize=8, loc="left"
        )
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("x from the west anchorage [m]")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
