"""Finite-element helpers shared by the structural models of the default bridge.

Cubic Hermite beam elements (value and slope at each node; :func:`bridgesim.bridge.modal.hermite_basis`)
with four-point Gauss quadrature, scattered into dense matrices; the three fields of a
symmetric deck section; the symmetry test and the sign rule of a mode. Used by
:mod:`bridgesim.bridge.greatbelt` (deflection theory) and :mod:`bridgesim.bridge.suspension` (the cables'
own motion); neither imports the other's elements.
"""

from __future__ import annotations

import numpy as np

from .modal import hermite_basis

__all__ = [
    "FIELDS",
    "assemble",
    "gauss_points",
    "hermite_dofs",
    "hermite_load",
    "hermite_matrix",
    "hermite_ops",
    "is_symmetric",
    "mode_signs",
]

#: the fields of a symmetric deck section, each solved on its own
FIELDS = ("vertical", "lateral", "torsional")


def gauss_points(x_nodes):
    """Four Gauss-Legendre points per element: lengths, local coordinates in [0, 1], points
    and weights (ne, 4) [m]; exact for the polynomial terms of the cubic elements."""
    g, wg = np.polynomial.legendre.leggauss(4)
    le = np.diff(x_nodes)
    xi = 0.5 * (g + 1)
    xq = x_nodes[:-1, None] + xi[None, :] * le[:, None]
    wq = 0.5 * wg[None, :] * le[:, None]
    return le, xi, xq, wq


def hermite_ops(x_nodes):
    """Per element and Gauss point: N, N', N'' (4 each) and weights."""
    le, xi, xq, wq = gauss_points(x_nodes)
    n, dn = hermite_basis(xi[None, :], le[:, None])
    L = le[:, None]
    ddn = np.array([(-6 + 12 * xi) / L**2, (-4 + 6 * xi) / L, (6 - 12 * xi) / L**2, (-2 + 6 * xi) / L])
    return n, dn, ddn, xq, wq  # n: (4, ne, nq)


def assemble(element, n_dof, dofs):
    """Scatter element matrices (ne, k, k) into a dense (n_dof, n_dof) matrix."""
    out = np.zeros((n_dof, n_dof))
    ne, k, _ = element.shape
    rows = np.repeat(dofs[:, :, None], k, axis=2)
    cols = np.repeat(dofs[:, None, :], k, axis=1)
    np.add.at(out, (rows, cols), element)
    return out


def hermite_dofs(n_elem, break_nodes=()):
    """DOFs (w_i, theta_i, w_i+1, theta_i+1) of each element, w_k = 2k, theta_k = 2k+1.

    At ``break_nodes`` the slope is not shared: the element to the right of such a node
    gets an extra slope DOF (numbered after the regular ones), as a string needs where it
    is held at a point (the cable over a pylon top may kink there).
    """
    e = np.arange(n_elem)
    dofs = np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=1)
    for k, node in enumerate(sorted(break_nodes)):
        dofs[node, 1] = 2 * (n_elem + 1) + k
    return dofs


def hermite_matrix(ops, coef, which_a, which_b):
    """Element matrices (ne, 4, 4) of integral coef a_i b_j dx, a and b among N, N', N''
    ("n", "dn", "ddn"); ``coef`` a number or a function of x."""
    n, dn, ddn, xq, wq = ops
    basis = {"n": n, "dn": dn, "ddn": ddn}
    a, b = basis[which_a], basis[which_b]
    c = coef(xq) if callable(coef) else coef
    return np.einsum("ieq,jeq,eq->eij", a, b, np.broadcast_to(c, wq.shape) * wq)


def hermite_load(ops):
    """Element vectors (ne, 4) of a unit uniform load (integral N dx)."""
    n, _, _, _, wq = ops
    return np.einsum("ieq,eq->ei", n, wq)


def is_symmetric(values: np.ndarray) -> np.ndarray:
    """Per column: is the nodal field symmetric about the middle (symmetric meshes)?"""
    mirror = values[::-1]
    return np.linalg.norm(values - mirror, axis=0) < np.linalg.norm(values + mirror, axis=0)


def mode_signs(x, shapes) -> np.ndarray:
    """The sign (+1 or -1) per mode that makes its shape's projection on a fixed reference
    shape, (1 + x / L)^3 over the stations, positive: every mode's sign is then fixed by the
    shape itself, not by rounding, so exports and everything drawn in modal coordinates
    (the stationary start) are the same on every machine.

    The earlier rule (the largest |component| positive) was not: a symmetric or
    antisymmetric mode has two equally large components, and which one rounding made the
    larger changed with the LAPACK build. The reference shape is neither symmetric nor
    antisymmetric, so no mode of a symmetric bridge is orthogonal to it by symmetry.

    Parameters
    ----------
    x : ndarray
        Station positions [m].
    shapes : ndarray
        (stations, modes) one displacement field of each mode (any unit).

    Returns
    -------
    ndarray
        +1 or -1 per mode.
    """
    x = np.asarray(x, dtype=float)
    reference = (1.0 + (x - x[0]) / (x[-1] - x[0])) ** 3
    projection = reference @ shapes
    return np.where(projection < 0.0, -1.0, 1.0)
