"""Ride comfort at the driver's seat: ISO 2631-1 frequency weightings, weighted RMS and VDV.

ISO 2631-1:1997 (Annex A) defines each weighting as the product of a band limit (second
order Butterworth high pass at f1 and low pass at f2), an acceleration-velocity transition
and an upward step (s = 2 pi i f, omega_k = 2 pi f_k)::

    H_h = s^2 / (s^2 + s omega1 sqrt(2) + omega1^2)        H_l = omega2^2 / (s^2 + s omega2 sqrt(2) + omega2^2)
    H_t = (1 + s / omega3) / (1 + s / (Q4 omega4) + s^2 / omega4^2)
    H_s = (s^2 + s omega5 / Q5 + omega5^2) / (s^2 + s omega6 / Q6 + omega6^2)   (gain (f5/f6)^2 below f5)

with Wk (vertical): f1 0.4, f2 100, f3 = f4 12.5 Hz, Q4 0.63, f5 2.37 Hz, Q5 0.91, f6 3.35 Hz,
Q6 0.91; Wd (horizontal): f1 0.4, f2 100, f3 = f4 2.0 Hz, Q4 0.63, no upward step. The
weighted RMS is ``a_w = sqrt(mean(a_w(t)^2))`` and the vibration dose value
``VDV = (integral a_w(t)^4 dt)^(1/4)`` [m/s^1.75].

In the solver the weightings run as digital second-order sections at the structural step
(bilinear transform). The 100 Hz band limit is left out (it lies above the Nyquist
frequency at 0.01 s and changes the weights by 0.03 % at 16 Hz; the vehicle models hold
nothing above their 13 Hz wheel hop), so the weighting does not depend on the step.
The bilinear transform shifts frequency f to (f_s / pi) tan(pi f / f_s): 3 % at 10 Hz.

Accelerations at the driver's seat (a point of the first body at ``xi`` forward of its
centre of mass, ``eta`` to its left and ``h_s`` above the road): vertical
``z'' + xi theta'' + eta phi''``; lateral, towards the vehicle's left,
``d (p'' + e alpha'') - h_s phi'' + g phi`` (the road surface's lateral acceleration under
the vehicle, e above the deck's reference point, the seat's swing about a roll axis at
road level, and gravity's share along the tilted seat; the vehicle itself is in
quasi-static lateral equilibrium, so it adds none).
"""

from __future__ import annotations

import numpy as np

#: ISO 2631-1 weighting parameters: f1, f2, f3, f4 [Hz], Q4, f5 [Hz], Q5, f6 [Hz], Q6
#: (f5 = f6 = inf: no upward step). ISO 2631-1:1997 Table A.2, as reproduced in ISO 8041.
WEIGHTINGS = {
    "Wk": dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91, f6=3.35, Q6=0.91),
    "Wd": dict(f1=0.4, f2=100.0, f3=2.0, f4=2.0, Q4=0.63, f5=np.inf, Q5=1.0, f6=np.inf, Q6=1.0),
}
#: sections of each digital weighting (padded with pass-through sections)
N_SECTIONS = 3


def _sections(name: str, with_low_pass: bool = True):
    """The analog second-order sections (b, a), coefficients in descending powers of s."""
    p = WEIGHTINGS[name]
    w = {k: 2 * np.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6")}
    q = np.sqrt(0.5)
    out = [([1.0, 0.0, 0.0], [1.0, w["f1"] / q, w["f1"] ** 2])]  # high pass
    if with_low_pass:
        out.append(([0.0, 0.0, w["f2"] ** 2], [1.0, w["f2"] / q, w["f2"] ** 2]))
    out.append(([0.0, 1.0 / w["f3"], 1.0], [1.0 / w["f4"] ** 2, 1.0 / (p["Q4"] * w["f4"]), 1.0]))
    if np.isfinite(p["f5"]):
        out.append(([1.0, w["f5"] / p["Q5"], w["f5"] ** 2], [1.0, w["f6"] / p["Q6"], w["f6"] ** 2]))
    return out


def weighting_response(f_hz, name: str) -> np.ndarray:
    """|H(f)| of ISO 2631-1 weighting ``name`` ("Wk" or "Wd") [-].

    Examples
    --------
    >>> [round(float(v), 3) for v in weighting_response([1.0, 4.0, 8.0], "Wk")]
    [0.482, 0.967, 1.036]
    """
    s = 2j * np.pi * np.atleast_1d(np.asarray(f_hz, dtype=float))
    h = np.ones_like(s)
    for b, a in _sections(name):
        h *= np.polyval(b, s) / np.polyval(a, s)
    return np.abs(h)


def weighting_sos(name: str, dt: float) -> np.ndarray:
    """Digital second-order sections of a weighting at step ``dt`` [s]: (N_SECTIONS, 6)
    rows ``b0, b1, b2, 1, a1, a2`` (bilinear transform; pass-through rows pad)."""
    from scipy.signal import bilinear

    fs = 1.0 / dt
    rows = []
    for b, a in _sections(name, with_low_pass=False):
        bz, az = bilinear(b, a, fs)
        bz, az = np.pad(bz, (0, 3 - bz.size)), np.pad(az, (0, 3 - az.size))
        rows.append(np.concatenate([bz / az[0], az / az[0]]))
    if len(rows) > N_SECTIONS:
        raise ValueError(f"{name}: {len(rows)} sections at dt = {dt} s, more than {N_SECTIONS}")
    while len(rows) < N_SECTIONS:
        rows.append(np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0]))
    return np.array(rows)


def weighted(signal, name: str, dt: float) -> np.ndarray:
    """A signal [m/s^2] through the digital weighting (as the solver filters it)."""
    from scipy.signal import sosfilt

    return sosfilt(weighting_sos(name, dt), np.asarray(signal, dtype=float))


def weighted_rms(aw) -> float:
    """Weighted RMS acceleration [m/s^2] of a weighted signal."""
    aw = np.asarray(aw, dtype=float)
    return float(np.sqrt(np.mean(aw**2)))


def vibration_dose_value(aw, dt: float) -> float:
    """VDV = (sum a_w^4 dt)^(1/4) [m/s^1.75] of a weighted signal."""
    aw = np.asarray(aw, dtype=float)
    return float((np.sum(aw**4) * dt) ** 0.25)
