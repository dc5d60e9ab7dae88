"""The default structure: a linearised deck-and-cable finite-element model -> ModalModel.

Model (linearised deflection theory; e.g. Gimsing & Georgakis, *Cable Supported Bridges*,
ch. 4; Irvine, *Cable Structures*, 1981)
---------------------------------------------------------------------------------------
The continuous deck over the three spans is a beam with vertical bending stiffness
``EI_vertical``, lateral bending stiffness ``EI_lateral`` and St Venant torsional stiffness
``GJ``. It hangs from two main cables by inextensible hangers, so cables and deck share
vertical motion and the total mass ``m`` (deck, cables, hangers) moves as one. Under the
dead load ``w = m g`` the parabolic cables carry a horizontal tension
``H = w l^2 / (8 f)`` (both cables), the same in all three spans (cables continuous over
the saddles). Per unit length, for a vertical deflection ``v``:

* vertical: ``EI v'''' - H v'' + (w/H) h_add = q``, with the additional cable tension from
  cable extensibility, one value for the whole cable,
  ``h_add = 2 (E_c A_c / L_e) (w/H) integral v dx`` (the integral over all three spans;
  ``L_e = integral (ds/dx)^3 dx``, the cable's virtual length). In finite elements this
  is a rank-one stiffness ``k_c g g^T`` with ``g = integral N dx`` and
  ``k_c = 2 (E_c A_c/L_e)(w/H)^2``.
* torsion: ``-(GJ + H b^2/4) alpha'' + 2 (b/2)^2 (E_c A_c/L_e)(w/H)^2 integral alpha dx = t``;
  the two cables at ``y = -+ b/2`` move by ``-+ (b/2) alpha`` so their additional tensions
  have opposite signs.
* lateral: the deck (``EI_lateral p''''``) hangs from the cables by hangers of length
  ``l_h(x)``, which pull it back with the pendulum stiffness ``k_h = w_deck / l_h`` towards
  the cable's lateral position ``p_c``; the cable is a string with tension ``H``
  (``-H p_c'' + k_h (p_c - p) = 0``). The cable is taken massless laterally (its mass is
  lumped into the deck's, which keeps the deck-only modal normalisation of
  :mod:`bridgesim.bridge.modal`) and
  condensed out statically.

Vertical, lateral and torsional motion are uncoupled (symmetric section, shear centre at
the mass centre), so each field is solved on its own and the modes are merged by frequency.

Boundary conditions [A]: at the anchor blocks (x = 0, 2694 m) and at the pylons
(x = 535, 2159 m) the deck is held vertically, laterally and in torsion (bearings and wind
shoes), with free rotation about the bending axes (the deck is continuous through the
pylons). The cables are fixed laterally at the pylon tops and the anchorages.

Elements: cubic Hermite beams for h and p (and the condensed cable), linear elements for
torsion; consistent mass; 4-point Gauss quadrature (exact for the polynomial terms).

Calibration: ``EI_vertical``, ``GJ`` and ``EI_lateral`` are found (Brent's method) so that
the first symmetric vertical, torsional and lateral frequencies hit the targets of
:data:`bridgesim.parameters.TARGET_FREQUENCIES_HZ`. The cable axial stiffness
``E_c A_c`` is not calibrated: three targets fix three unknowns, and ``E_c A_c`` is the
best-known of the four (wire count and modulus), so it stays a graded parameter.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.linalg import eigh, solve
from scipy.optimize import brentq

from .. import parameters as P
from .fe import (
    FIELDS,
    assemble,
    hermite_dofs,
    hermite_load,
    hermite_matrix,
    hermite_ops,
    is_symmetric,
    mode_signs,
)
from .modal import ModalModel

#: The structural models :func:`build` makes (:class:`DeckCableParameters`.structure).
STRUCTURES = ("cable_dofs", "deflection_theory")


@dataclass(frozen=True)
class DeckCableParameters:
    """Structural parameters of the deck-and-cable model (SI units).

    Stiffnesses left as ``None`` are calibrated to the target frequencies. Defaults and
    their sources are in :mod:`bridgesim.parameters`.

    Parameters
    ----------
    spans_m : tuple of float
        Span lengths, west to east [m].
    mass_per_length : float
        Mass of the whole suspended structure per unit length m [kg/m].
    inertia_per_length : float
        Its mass moment of inertia per unit length I [kg m^2/m].
    cable_sag_m : float
        Main-span cable sag f [m].
    cable_area_m2, cable_modulus_pa, cable_steel_density : float
        Steel area of one cable [m^2], its Young's modulus [Pa] and density [kg/m^3].
    cable_spacing_m : float
        Distance between the two cable planes b [m].
    cable_midspan_clearance_m, cable_anchor_clearance_m : float
        Cable height above the deck at midspan and at the anchor blocks [m].
    min_hanger_length_m : float
        Shortest hanger length used for the pendulum stiffness [m].
    gravity : float
        [m/s^2].
    EI_vertical, EI_lateral, GJ : float or None
        Deck bending stiffnesses [N m^2] and St Venant torsional stiffness [N m^2].
    elements_per_span : tuple of int
        Beam elements per span.
    include_cables : bool
        Include the cables' stiffness (False: the bare deck, for special-case tests).
    targets_hz : tuple of float
        First symmetric vertical, torsional and lateral target frequencies [Hz].
    structure : {"cable_dofs", "deflection_theory"}
        The model: the cables' own motion as degrees of freedom with the support
        conditions below (:mod:`bridgesim.bridge.suspension`), or this module's deflection theory
        (cables tied to the deck, the deck held at the pylons; the fields below unused).
    pylon_vertical_bearing, pylon_lateral_bearing : bool
        Vertical (and with it torsional) and lateral bearings of the deck at the pylons.
    longitudinal_buffers : {"locked", "free"}
        The deck's longitudinal support at the anchor blocks under dynamic loads.
    hanger_axial_stiffness_n : float
        E A of one hanger [N].
    hanger_spacing_m : float
        Hanger spacing along each cable [m].
    pylon_longitudinal_stiffness_n_per_m : float
        Longitudinal stiffness of a pylon top against the cable saddles [N/m].
    """

    spans_m: tuple = P.SPANS_M
    mass_per_length: float = P.MASS_PER_LENGTH
    inertia_per_length: float = P.INERTIA_PER_LENGTH
    cable_sag_m: float = P.CABLE_SAG_M
    cable_area_m2: float = P.CABLE_AREA_M2
    cable_modulus_pa: float = P.CABLE_MODULUS_PA
    cable_steel_density: float = P.CABLE_STEEL_DENSITY
    cable_spacing_m: float = P.CABLE_SPACING_M
    cable_midspan_clearance_m: float = P.CABLE_MIDSPAN_CLEARANCE_M
    cable_anchor_clearance_m: float = P.CABLE_ANCHOR_CLEARANCE_M
    min_hanger_length_m: float = P.MIN_HANGER_LENGTH_M
    gravity: float = P.GRAVITY
    EI_vertical: float | None = None
    EI_lateral: float | None = None
    GJ: float | None = None
    elements_per_span: tuple = P.ELEMENTS_PER_SPAN
    include_cables: bool = True
    targets_hz: tuple = (
        P.TARGET_FREQUENCIES_HZ["vertical"],
        P.TARGET_FREQUENCIES_HZ["torsional"],
        P.TARGET_FREQUENCIES_HZ["lateral"],
    )
    structure: str = P.BRIDGE_STRUCTURE
    pylon_vertical_bearing: bool = P.PYLON_VERTICAL_BEARING
    pylon_lateral_bearing: bool = P.PYLON_LATERAL_BEARING
    longitudinal_buffers: str = P.LONGITUDINAL_BUFFERS
    hanger_axial_stiffness_n: float = P.HANGER_AXIAL_STIFFNESS_N
    hanger_spacing_m: float = P.HANGER_SPACING_M
    pylon_longitudinal_stiffness_n_per_m: float = P.PYLON_LONGITUDINAL_STIFFNESS_N_PER_M

    def __post_init__(self):
        if self.structure not in STRUCTURES:
            raise ValueError(f"structure {self.structure!r}: use one of {STRUCTURES}")
        if self.longitudinal_buffers not in ("locked", "free"):
            raise ValueError(f"longitudinal_buffers {self.longitudinal_buffers!r}: use 'locked' or 'free'")
        for name in ("hanger_axial_stiffness_n", "hanger_spacing_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive")
        if not self.pylon_longitudinal_stiffness_n_per_m >= 0:
            raise ValueError("pylon_longitudinal_stiffness_n_per_m must be >= 0")
        if len(self.spans_m) != len(self.elements_per_span):
            raise ValueError("spans_m and elements_per_span must have the same length")
        for name in ("mass_per_length", "inertia_per_length", "cable_sag_m", "cable_area_m2", "cable_modulus_pa"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive")
        if any(n < 1 for n in self.elements_per_span) or any(s <= 0 for s in self.spans_m):
            raise ValueError("spans and element counts must be positive")

    @property
    def main_span_index(self) -> int:
        """Index of the longest span in ``spans_m``."""
        return int(np.argmax(self.spans_m))

    def nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """Node positions [m] from the west anchorage and the indices of the support
        nodes (span ends)."""
        xs, supports, x0 = [0.0], [0], 0.0
        for span, n in zip(self.spans_m, self.elements_per_span):
            xs.extend(x0 + span * np.arange(1, n + 1) / n)
            x0 += span
            supports.append(len(xs) - 1)
        return np.array(xs), np.array(supports)


# ---------------------------------------------------------------------------------------
# Cable
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CableState:
    """Dead-load state of the main cables (both cables together)."""

    H: float  # horizontal dead-load tension, both cables together [N]
    w: float  # dead load per unit length [N/m]
    virtual_length: float  # L_e = integral (ds/dx)^3 dx of one cable [m]
    k_extension: float  # k_c = 2 E A / L_e (w/H)^2, both cables [N/m^3]
    w_deck: float  # share of the dead load hung on the hangers (not cable) [N/m]


def cable_state(par: DeckCableParameters) -> CableState:
    """Dead-load state of the cables from the main-span sag (parabolic cable).

    ``H = w l^2 / (8 f)`` with the dead load ``w = m g`` (deflection theory; e.g. Gimsing
    & Georgakis, *Cable Supported Bridges*, ch. 4; Irvine, *Cable Structures*, 1981).

    Parameters
    ----------
    par : DeckCableParameters

    Returns
    -------
    CableState
        Tension [N], dead load [N/m], virtual length [m], extension stiffness [N/m^3],
        deck share of the dead load [N/m].
    """
    w = par.mass_per_length * par.gravity
    l_main = par.spans_m[par.main_span_index]
    H = w * l_main**2 / (8 * par.cable_sag_m)
    xs = np.linspace(0, sum(par.spans_m), 20001)
    dz = np.gradient(cable_height(par, xs), xs)
    integrand = (1 + dz**2) ** 1.5
    L_e = float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(xs)))
    k_c = 2 * par.cable_modulus_pa * par.cable_area_m2 / L_e * (w / H) ** 2
    m_cable = 2 * par.cable_area_m2 * par.cable_steel_density
    return CableState(
        H=H, w=w, virtual_length=L_e, k_extension=k_c, w_deck=(par.mass_per_length - m_cable) * par.gravity
    )


def cable_height(par: DeckCableParameters, x: np.ndarray) -> np.ndarray:
    """Cable height above the deck: parabolas of equal H in every span.

    ``par`` gives the geometry; ``x`` [m] are positions from the west anchorage;
    returns the heights [m].

    Main span: lowest at midspan (``cable_midspan_clearance_m``), ``sag`` higher at the
    pylons. Side spans: the chord from the anchorage (``cable_anchor_clearance_m``) to the
    pylon top, less the side-span sag ``f_s = f (l_s / l)^2`` (same H and w).
    """
    x = np.asarray(x, dtype=float)
    spans = np.array(par.spans_m)
    ends = np.concatenate([[0.0], np.cumsum(spans)])
    i_main = par.main_span_index
    l_main, f = spans[i_main], par.cable_sag_m
    top = par.cable_midspan_clearance_m + f
    z = np.empty_like(x)
    for i, (a, b) in enumerate(zip(ends[:-1], ends[1:])):
        sel = (x >= a) & (x <= b)
        xi = (x[sel] - a) / (b - a)
        sag = f * (spans[i] / l_main) ** 2 * 4 * xi * (1 - xi)
        if i == i_main:
            z[sel] = top - sag
        elif i < i_main:
            z[sel] = par.cable_anchor_clearance_m + (top - par.cable_anchor_clearance_m) * xi - sag
        else:
            z[sel] = top + (par.cable_anchor_clearance_m - top) * xi - sag
    return z


@dataclass
class FieldSystem:
    """One field of the deflection-theory model: the fields every model's system holds
    (``field``, ``K``, ``M``, ``free``, ``n_full``: :class:`bridgesim.bridge.structure.FieldSystem`)
    and this model's own.

    Attributes
    ----------
    hermite : bool
        Whether the DOFs are Hermite (value, slope) pairs.
    load : ndarray
        Consistent vector of a unit uniform load over all spans (full).
    """

    field: str
    K: np.ndarray
    M: np.ndarray
    free: np.ndarray  # free DOF indices of the full field vector
    n_full: int
    hermite: bool
    load: np.ndarray  # consistent vector of a unit uniform load over all spans (full)


def assemble_field(field: str, par: DeckCableParameters, stiffness: float) -> FieldSystem:
    """Stiffness and mass of one field, supports removed.

    Parameters
    ----------
    field : {"vertical", "lateral", "torsional"}
    par : DeckCableParameters
    stiffness : float
        The deck's stiffness for the field: EI_vertical, EI_lateral or GJ [N m^2].

    Returns
    -------
    FieldSystem
    """
    x, supports = par.nodes()
    ne = x.size - 1
    cab = cable_state(par) if par.include_cables else None
    if field in ("vertical", "lateral"):
        ops = hermite_ops(x)
        dofs = hermite_dofs(ne)
        nd = 2 * x.size
        M = assemble(hermite_matrix(ops, par.mass_per_length, "n", "n"), nd, dofs)
        K = assemble(hermite_matrix(ops, stiffness, "ddn", "ddn"), nd, dofs)
        load = np.zeros(nd)
        np.add.at(load, dofs, hermite_load(ops))
        constrained = 2 * supports
        free = np.setdiff1d(np.arange(nd), constrained)
        if cab is not None and field == "vertical":
            K += assemble(hermite_matrix(ops, cab.H, "dn", "dn"), nd, dofs)
            K += cab.k_extension * np.outer(load, load)
        K, M = K[np.ix_(free, free)], M[np.ix_(free, free)]
        if cab is not None and field == "lateral":

            def k_hanger(xq):
                return cab.w_deck / np.maximum(cable_height(par, xq.ravel()).reshape(xq.shape), par.min_hanger_length_m)

            hanger = hermite_matrix(ops, k_hanger, "n", "n")
            # cable DOFs: slopes not shared at the interior supports (pylon tops)
            interior = supports[1:-1]
            cdofs = hermite_dofs(ne, interior)
            ncd = nd + interior.size
            cfree = np.setdiff1d(np.arange(ncd), constrained)
            Kcc = assemble(hermite_matrix(ops, cab.H, "dn", "dn") + hanger, ncd, cdofs)[np.ix_(cfree, cfree)]
            Kdd = assemble(hanger, nd, dofs)[np.ix_(free, free)]
            Kdc = np.zeros((nd, ncd))
            np.add.at(Kdc, (np.repeat(dofs[:, :, None], 4, 2), np.repeat(cdofs[:, None, :], 4, 1)), -hanger)
            Kdc = Kdc[np.ix_(free, cfree)]
            # static condensation of the massless cable: K_dd - K_dc K_cc^-1 K_cd
            K = K + Kdd - Kdc @ solve(Kcc, Kdc.T, assume_a="pos")
        return FieldSystem(field, 0.5 * (K + K.T), M, free, nd, True, load)
    if field == "torsional":
        le = np.diff(x)
        dofs = np.stack([np.arange(ne), np.arange(ne) + 1], axis=1)
        nd = x.size
        GJ_eff = stiffness + (cab.H * (par.cable_spacing_m / 2) ** 2 if cab else 0.0)
        ke = GJ_eff / le[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]])
        me = par.inertia_per_length * le[:, None, None] / 6 * np.array([[2.0, 1.0], [1.0, 2.0]])
        K, M = assemble(ke, nd, dofs), assemble(me, nd, dofs)
        load = np.zeros(nd)
        np.add.at(load, dofs, np.repeat(le[:, None] / 2, 2, axis=1))
        if cab is not None:
            K += cab.k_extension * (par.cable_spacing_m / 2) ** 2 * np.outer(load, load)
        free = np.setdiff1d(np.arange(nd), supports)
        return FieldSystem(field, K[np.ix_(free, free)], M[np.ix_(free, free)], free, nd, False, load)
    raise ValueError(f"unknown field {field!r}; use one of {FIELDS}")


def solve_field(system: FieldSystem, n_modes: int):
    """Lowest ``n_modes`` eigenpairs of a field, M-normalised.

    Returns
    -------
    f_hz : ndarray
        Frequencies [Hz].
    values : ndarray
        (nodes, modes) nodal values (1/sqrt(kg) for h and p; rad/sqrt(kg m^2) for alpha).
    slopes : ndarray or None
        (nodes, modes) nodal slopes [1/(sqrt(kg) m)] of Hermite fields, else None.
    """
    n = min(n_modes, system.K.shape[0])
    lam, vec = eigh(system.K, system.M, subset_by_index=[0, n - 1])
    full = np.zeros((system.n_full, n))
    full[system.free] = vec
    f_hz = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
    if system.hermite:
        return f_hz, full[0::2], full[1::2]
    return f_hz, full, None


def first_symmetric_frequency(field: str, par: DeckCableParameters, stiffness: float) -> float:
    """Frequency [Hz] of the first symmetric mode of ``field`` for a deck ``stiffness`` [N m^2]."""
    f_hz, values, _ = solve_field(assemble_field(field, par, stiffness), 6)
    sym = is_symmetric(values)
    if not sym.any():
        raise RuntimeError(f"no symmetric {field} mode among the lowest six")
    return float(f_hz[np.flatnonzero(sym)[0]])


def calibrate_stiffness(field: str, par: DeckCableParameters, target_hz: float, bracket: tuple) -> float:
    """The deck stiffness [N m^2] that puts the field's first symmetric mode of the
    deflection-theory model at ``target_hz``: Brent's method on log10 of the stiffness
    inside ``bracket`` [N m^2], to 1e-12 relative.

    Raises
    ------
    ValueError
        The target cannot be reached inside the bracket.
    """
    lo, hi = bracket

    def miss(log_k):
        return first_symmetric_frequency(field, par, 10.0**log_k) - target_hz

    a, b = np.log10(lo), np.log10(hi)
    if miss(a) > 0:
        raise ValueError(
            f"the {field} target {target_hz} Hz is below what the cables alone give "
            f"({miss(a) + target_hz:.4f} Hz): no positive deck stiffness can reach it"
        )
    if miss(b) < 0:
        raise ValueError(f"the {field} target {target_hz} Hz is out of reach below stiffness {hi:g}")
    return 10.0 ** brentq(miss, a, b, xtol=1e-12, rtol=1e-12)


def build_modes(par: DeckCableParameters, n_modes: int, zeta: float) -> ModalModel:
    """The lowest ``n_modes`` modes of the calibrated deflection-theory model as a ModalModel
    (``par`` calibrated: bridgesim.bridge.structure.calibrate), every field merged by frequency."""
    x, _ = par.nodes()
    ns = x.size
    parts = []
    stiff = {"vertical": par.EI_vertical, "lateral": par.EI_lateral, "torsional": par.GJ}
    for field in FIELDS:
        f_hz, values, slopes = solve_field(assemble_field(field, par, stiff[field]), n_modes)
        parts.append((field, f_hz, values, slopes))
    f_all = np.concatenate([p[1] for p in parts])
    order = np.argsort(f_all, kind="stable")[:n_modes]
    h, p, a = (np.zeros((ns, f_all.size)) for _ in range(3))
    dh, dp = np.zeros_like(h), np.zeros_like(h)
    kinds = []
    col = 0
    for field, f_hz, values, slopes in parts:
        sl = slice(col, col + f_hz.size)
        if field == "vertical":
            h[:, sl], dh[:, sl] = values, slopes
        elif field == "lateral":
            p[:, sl], dp[:, sl] = values, slopes
        else:
            a[:, sl] = values
        kinds += [field] * f_hz.size
        col += f_hz.size
    sign = mode_signs(x, h + p + a)
    h, p, a, dh, dp = (arr * sign for arr in (h, p, a, dh, dp))
    sel = order
    meta = {"source": "bridgesim.bridge.greatbelt.build", "parameters": {k: v for k, v in asdict(par).items()}}
    return ModalModel(
        x=x,
        f_hz=f_all[sel],
        zeta=np.full(sel.size, zeta),
        h=h[:, sel],
        p=p[:, sel],
        alpha=a[:, sel],
        m=np.full(ns, par.mass_per_length),
        I=np.full(ns, par.inertia_per_length),
        dh=dh[:, sel],
        dp=dp[:, sel],
        kind=tuple(kinds[i] for i in sel),
        meta=meta,
    )
