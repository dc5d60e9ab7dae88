"""Wheel loads: dynamic load coefficients, tyre lift-off, and what each crossing recorded.

The dynamic load coefficient of a wheel is the standard deviation of its tyre force over
its mean (Sweatman 1983; Cebon 1999, *Handbook of Vehicle-Road Interaction*, ch. 7)::

    DLC = sigma_F / F_mean

It is given three ways, each checking the others:

* :func:`dynamic_load_coefficient`: from the linear model in the frequency domain, the
  wheel-force receptance (:func:`wheel_force_receptance`) over an ISO 8608 road with the
  transverse coherence of :mod:`bridgesim.vehicles.roughness` and each axle's delay
  (random-vibration theory, Newland 1993, ch. 7). Bilateral contact, rigid road.
* per crossing from the solver: every wheel's force over its time on the deck, deck
  motion and lift-off included, from the kernel's per-wheel sums (:func:`dlc_from_sums`;
  the table of each crossing is :func:`bridgesim.studies.recorders.crossing_tables`);
* in closed form for a quarter vehicle (:func:`quarter_vehicle_tyre_receptance`), with the
  road amplitude at which a harmonic road first lifts the wheel
  (:func:`lift_off_amplitude`).

With Gaussian wheel forces, lift-off (F < 0) happens a fraction Phi(-1 / DLC) of the time,
so a DLC of 0.3 already lifts a wheel for about 0.04 % of its crossing; above ~0.25 the
contact law matters (:class:`bridgesim.solver.coupling.SolverSettings` ``unilateral_contact``).
"""

from __future__ import annotations

import numpy as np

from .. import parameters as P
from .models import VehicleModel
from .roughness import iso8608_psd, isotropic_coherence


# ---------------------------------------------------------------------------------------
# frequency domain
# ---------------------------------------------------------------------------------------
def wheel_force_receptance(model: VehicleModel, f_hz) -> np.ndarray:
    """Tyre forces per unit road height under each wheel, harmonic at frequency f.

    With ``D(omega) = K - omega^2 M + i omega C``, tyre impedance
    ``T = diag(k_t + i omega c_t)`` and ``B`` placing the tyres on their wheel DOFs, the
    wheel forces for road heights ``r`` are ``F = T (I - B^T D^-1 B T) r`` (compressive +).

    Parameters
    ----------
    model : VehicleModel
    f_hz : array_like
        Frequencies [Hz].

    Returns
    -------
    ndarray
        (frequencies, wheels, road inputs) complex receptance [N/m].

    Examples
    --------
    >>> from bridgesim.vehicles.models import build
    >>> car = build("car")
    >>> H0 = wheel_force_receptance(car, [0.0])[0]
    >>> bool(np.allclose(H0.sum(axis=1), 0.0, atol=1e-6))  # lifting the whole road moves, not loads
    True
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    nw = model.n_wheels
    B = np.zeros((model.n_dof, nw))
    B[model.wheel_dof, np.arange(nw)] = 1.0
    out = np.empty((f.size, nw, nw), dtype=complex)
    for k, omega in enumerate(2.0 * np.pi * f):
        T = np.diag(model.k_t + 1j * omega * model.c_t)
        D = model.K - omega**2 * model.M + 1j * omega * model.C
        out[k] = T @ (np.eye(nw) - B.T @ np.linalg.solve(D, B @ T))
    return out


def static_wheel_forces(model: VehicleModel) -> np.ndarray:
    """Static tyre force of every wheel station on a flat road [N] (compressive +)."""
    u = model.static_state()
    zero = np.zeros(model.n_wheels)
    return model.contact_forces(u, np.zeros_like(u), zero, zero)


def dynamic_load_coefficient(
    model: VehicleModel,
    speed_ms: float,
    road_class: str = P.ROAD_CLASS,
    band=P.ROAD_BAND,
    coherence=isotropic_coherence,
    n_points: int = 3000,
) -> np.ndarray:
    """DLC of every wheel of a vehicle at constant speed on an ISO 8608 road (linear model).

    The road under wheel a is the profile of its track line delayed by its distance d_a
    behind the front, so the cross-spectrum of the inputs at spatial frequency n is
    ``G_d(n) gamma(n, |y_a - y_b|) exp(-2 pi i n (d_a - d_b))``; the force variance is
    ``int G_d(n) [H Gamma H^*]_ww dn`` over the band with H at temporal frequency n v.

    Parameters
    ----------
    model : VehicleModel
    speed_ms : float
        Speed [m/s].
    road_class : str
        ISO 8608 class (geometric-mean level).
    band : (float, float)
        Spatial-frequency band [cycles/m] (that of the synthesised roads by default).
    coherence : callable
        ``gamma(n, b)`` between tracks b apart [-].
    n_points : int
        Log-spaced integration points over the band.

    Returns
    -------
    ndarray
        (wheels,) DLC [-].

    Examples
    --------
    >>> from bridgesim.vehicles.models import build
    >>> round(float(dynamic_load_coefficient(build("truck_loaded"), 80 / 3.6, "B")[0]), 2)
    0.06
    """
    if speed_ms <= 0:
        raise ValueError(f"speed_ms must be positive, got {speed_ms}")
    n = np.geomspace(band[0], band[1], n_points)
    H = wheel_force_receptance(model, n * speed_ms)
    G = iso8608_psd(n, road_class)
    y, d = model.wheel_left_offset, model.wheel_behind_front
    b = np.abs(y[:, None] - y[None, :])
    integrand = np.empty((n.size, model.n_wheels))
    for k in range(n.size):
        gamma = coherence(n[k], b) * np.exp(-2j * np.pi * n[k] * (d[:, None] - d[None, :]))
        integrand[k] = G[k] * np.einsum("wa,ab,wb->w", H[k], gamma, H[k].conj()).real
    variance = np.trapezoid(integrand, n, axis=0)
    return np.sqrt(variance) / static_wheel_forces(model)


def dlc_table(models=None, speeds_kmh=(50.0, 80.0, 110.0), road_classes="ABC"):
    """DLC of every axle of every class over speeds and road classes (linear model).

    Parameters
    ----------
    models : dict, optional
        {class name: VehicleModel}; default :func:`bridgesim.vehicles.models.default_fleet`.
    speeds_kmh : sequence of float
        Speeds [km/h].
    road_classes : iterable of str
        ISO 8608 classes.

    Returns
    -------
    pandas.DataFrame
        Columns ``class``, ``road_class``, ``speed_kmh``, ``axle`` (1 the front),
        ``group``, ``static_load_kN`` (per wheel station), ``dlc`` (the larger of the
        axle's two wheel stations).
    """
    import pandas as pd

    from .models import default_fleet

    models = default_fleet() if models is None else models
    rows = []
    for name, model in models.items():
        fstat = static_wheel_forces(model)
        for road in road_classes:
            for v in speeds_kmh:
                dlc = dynamic_load_coefficient(model, P.kmh_to_ms(v), road)
                for a in range(model.axle_of_wheel.max() + 1):
                    on = model.axle_of_wheel == a
                    rows.append(
                        {
                            "class": name,
                            "road_class": road,
                            "speed_kmh": float(v),
                            "axle": a + 1,
                            "group": model.axle_group[a],
                            "static_load_kN": float(fstat[on].mean() / 1e3),
                            "dlc": float(dlc[on].max()),
                        }
                    )
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------
# quarter vehicle
# ---------------------------------------------------------------------------------------
def quarter_vehicle(
    sprung_kg: float,
    unsprung_kg: float,
    k_s: float,
    c_s: float,
    k_t: float,
    c_t: float = 0.0,
    name: str = "quarter vehicle",
) -> VehicleModel:
    """A quarter vehicle (body bounce z and one wheel w) as a :class:`VehicleModel`.

    Parameters
    ----------
    sprung_kg, unsprung_kg : float
        Body and wheel masses [kg].
    k_s, c_s : float
        Suspension stiffness [N/m] and damping [N s/m].
    k_t, c_t : float
        Tyre stiffness [N/m] and damping [N s/m].

    Returns
    -------
    VehicleModel
        Two DOFs (z, w), one wheel at the front bumper on the centreline.

    Examples
    --------
    >>> qv = quarter_vehicle(4000.0, 400.0, 300e3, 12e3, 1.8e6)
    >>> round(float(static_wheel_forces(qv)[0]))  # the weight of both masses [N]
    43149
    """
    M = np.diag([sprung_kg, unsprung_kg])
    K = np.array([[k_s, -k_s], [-k_s, k_s + k_t]])
    C = np.array([[c_s, -c_s], [-c_s, c_s + c_t]])
    return VehicleModel(
        name=name,
        length=0.5,
        M=M,
        C=C,
        K=K,
        gravity_load=-P.GRAVITY * np.array([sprung_kg, unsprung_kg]),
        wheel_dof=np.array([1]),
        wheel_behind_front=np.array([0.0]),
        wheel_left_offset=np.array([0.0]),
        k_t=np.array([float(k_t)]),
        c_t=np.array([float(c_t)]),
        axle_of_wheel=np.array([0]),
        axle_group=("axle1",),
        transform=np.eye(2),
        dof_kind=("z", "wheel"),
        full_mass=np.array([sprung_kg, unsprung_kg], dtype=float),
        params={"axles": [dict(m_u=float(unsprung_kg))]},
    )


def quarter_vehicle_tyre_receptance(sprung_kg, unsprung_kg, k_s, c_s, k_t, c_t, f_hz):
    """Tyre force per unit road height of a quarter vehicle, in closed form.

    With the suspension impedance ``Z = k_s + i omega c_s`` and the tyre's
    ``T = k_t + i omega c_t``, the body's apparent mass seen by the wheel is
    ``m_s Z / (Z - m_s omega^2)``; the wheel moves ``X_u / R = T / (T - m_u omega^2 -
    omega^2 m_s Z / (Z - m_s omega^2))`` per unit road height R, and the dynamic tyre
    force (compressive +) is the inertia force of both masses,
    ``H_F = -omega^2 [m_s Z / (Z - m_s omega^2) + m_u] X_u / R`` (e.g. Cebon 1999, ch. 5;
    Wong 2008, *Theory of Ground Vehicles*, ch. 7).

    Parameters
    ----------
    sprung_kg, unsprung_kg : float
        [kg].
    k_s, c_s, k_t, c_t : float
        [N/m], [N s/m], [N/m], [N s/m].
    f_hz : array_like
        Frequency [Hz].

    Returns
    -------
    ndarray
        Complex receptance [N/m].
    """
    omega = 2.0 * np.pi * np.asarray(f_hz, dtype=float)
    Z = k_s + 1j * omega * c_s
    T = k_t + 1j * omega * c_t
    body = sprung_kg * Z / (Z - sprung_kg * omega**2)
    x_wheel = T / (T - unsprung_kg * omega**2 - omega**2 * body)
    return -(omega**2) * (body + unsprung_kg) * x_wheel


def lift_off_amplitude(sprung_kg, unsprung_kg, k_s, c_s, k_t, c_t, wavelength_m, speed_ms) -> float:
    """Amplitude of a harmonic road at which a quarter vehicle's wheel first leaves it [m].

    In steady state the tyre force is ``W + a |H_F| sin(...)`` with the static load
    ``W = (m_s + m_u) g``; it first reaches zero at ``a = W / |H_F(v / wavelength)|``.

    Parameters
    ----------
    sprung_kg, unsprung_kg, k_s, c_s, k_t, c_t : float
        As :func:`quarter_vehicle_tyre_receptance`.
    wavelength_m : float
        Road wavelength [m].
    speed_ms : float
        Speed [m/s].

    Returns
    -------
    float
        [m].

    Examples
    --------
    >>> a = lift_off_amplitude(4000.0, 400.0, 300e3, 12e3, 1.8e6, 0.0, 2.0, 20.0)  # 10 Hz, near the wheel hop
    >>> round(a * 1e3, 1)  # mm
    14.5
    """
    H = quarter_vehicle_tyre_receptance(sprung_kg, unsprung_kg, k_s, c_s, k_t, c_t, speed_ms / wavelength_m)
    return float((sprung_kg + unsprung_kg) * P.GRAVITY / abs(H))


# ---------------------------------------------------------------------------------------
# what the crossings recorded
# ---------------------------------------------------------------------------------------
def dlc_from_sums(steps, dev_sum, dev_sq_sum, static_force):
    """DLC from the sums the solver keeps: n, sum(F - F_s) and sum((F - F_s)^2).

    Shifting by the static force F_s keeps the sums small (no cancellation).

    Returns
    -------
    (dlc, mean) : ndarray, ndarray
        DLC [-] (NaN where there are fewer than two samples) and mean force [N].
    """
    steps = np.asarray(steps, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_dev = dev_sum / steps
        variance = np.maximum(dev_sq_sum / steps - mean_dev**2, 0.0)
        mean = static_force + mean_dev
        dlc = np.where(steps > 1, np.sqrt(variance) / mean, np.nan)
    return dlc, mean
