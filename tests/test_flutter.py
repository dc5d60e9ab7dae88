"""Flutter (bridgesim.bridge.flutter, bridgesim.bridge.flutter_derivatives) against
Theodorsen's tables, the quasi-steady limit, an independent solution of the 2-DOF
section's flutter determinant, Selberg's formula and the section's divergence in closed
form.

Tolerances are stated at each test: the tables' printed digits, the slow approach of
C(k) to 1 (F - 1 is of order k ln k), the frequency iteration's and the wind grid's
interpolation error where two solvers meet, the formula's own accuracy where an
approximation is compared.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.bridge import flutter as FL
from bridgesim.bridge import flutter_derivatives as FD

ROOT = Path(__file__).resolve().parent.parent
#: the Great Belt's deck as a section: its width, mass and inertia per metre, its first
#: symmetric vertical and torsional frequencies [Hz]
B, MASS, INERTIA, F_V, F_T = P.DECK_WIDTH_M, P.MASS_PER_LENGTH, P.INERTIA_PER_LENGTH, 0.100, 0.278


def test_theodorsen_s_function_is_his_table():
    """C(k) at k = 0.1, 0.5, 1.0 against Theodorsen's tabulated values (NACA Report 496,
    as reprinted by Bisplinghoff, Ashley & Halfman 1955, Table 5-1) to their 4 digits, and
    its limits C(0) = 1 and C(inf) = 1/2."""
    C = FD.theodorsen([0.1, 0.5, 1.0])
    np.testing.assert_allclose(C.real, [0.8319, 0.5979, 0.5394], atol=1e-4)
    np.testing.assert_allclose(C.imag, [-0.1723, -0.1507, -0.1003], atol=1e-4)
    assert FD.theodorsen(0.0)[0] == 1.0
    assert abs(FD.theodorsen(1e4)[0] - 0.5) < 1e-4


@pytest.mark.parametrize("reduced_velocity, tol", [(200.0, 0.03), (1000.0, 0.006)])
def test_flat_plate_tends_to_the_quasi_steady_plate(reduced_velocity, tol):
    """At high reduced velocity the flat plate's heave damping, lift slope and moment slope
    tend to the quasi-steady plate's, C_L' = 2 pi and C_M' = pi/2 about mid-chord, and so
    to the project's quasi-steady heave damping 1/2 rho U B (C_L' + C_D) with C_D = 0. The
    tolerance is F(k) - 1 at that reduced velocity (2.8 % at V_r = 200, 0.5 % at 1000)."""
    K = 2 * np.pi / reduced_velocity
    d = FD.flat_plate_values(K)
    assert -K * d["H1"] / (2 * np.pi) == pytest.approx(1.0, abs=tol)
    assert K**2 * d["H3"] / (2 * np.pi) == pytest.approx(1.0, abs=tol)
    assert K**2 * d["A3"] / (np.pi / 2) == pytest.approx(1.0, abs=tol)


def _section_integrals():
    """The 2-DOF section as modes: heave and twist of unit span, mass-normalised."""
    out = {a + b: np.zeros((2, 2)) for a in "hpa" for b in "hpa"}
    out["hh"][0, 0] = 1 / MASS
    out["aa"][1, 1] = 1 / INERTIA
    out["ha"][0, 1] = out["ah"][1, 0] = 1 / np.sqrt(MASS * INERTIA)
    return out


def _theodorsen_determinant(rho=P.AIR_DENSITY):
    """The section's flutter speed by Theodorsen's own route, independent of the flutter
    derivatives and of the p-k solver: his lift and moment in h and alpha (Bisplinghoff,
    Ashley & Halfman 1955, eq. 5-308, elastic axis at mid-chord, h up here), harmonic
    motion, the structural damping g that makes each k neutral from the determinant's
    eigenvalues Z = (omega_a / omega)^2 (1 + i g); flutter where g = 0."""
    from scipy.special import hankel2

    b = B / 2
    w_a = 2 * np.pi * F_T
    D = np.diag([MASS * (F_V / F_T) ** 2, INERTIA])
    Ms = np.diag([MASS, INERTIA])
    ks = np.linspace(1.0, 0.05, 40_000)
    roots = []
    for k in ks:
        C = hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))
        r = b / k  # U / omega
        A = np.array(
            [
                [np.pi * rho * b * b - 2j * np.pi * rho * r * b * C, np.pi * rho * b * b * 1j * r
                 + 2 * np.pi * rho * r * b * C * (r + 0.5j * b)],
                [-1j * np.pi * rho * r * b * b * C, np.pi * rho * b * b * (b * b / 8 - 0.5j * r * b)
                 + np.pi * rho * r * b * b * C * (r + 0.5j * b)],
            ]
        )  # fmt: skip
        roots.append(np.sort_complex(np.linalg.eigvals(np.linalg.solve(D, Ms + A))))
    roots = np.array(roots)
    best = np.inf
    for j in range(2):
        g = roots[:, j].imag / roots[:, j].real
        for i in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
            t = g[i] / (g[i] - g[i + 1])
            re = roots[i, j].real + t * (roots[i + 1, j].real - roots[i, j].real)
            k = ks[i] + t * (ks[i + 1] - ks[i])
            if re > 0:
                best = min(best, w_a / np.sqrt(re) * b / k)
    return best


def test_the_section_s_flutter_speed_is_theodorsen_s_and_selberg_s_beside_it():
    """The Great Belt deck as a flat-plate 2-DOF section: the p-k multi-mode solver on its
    two modes against Theodorsen's determinant solved on its own (1 %: measured 1e-5, the
    p-k wind grid of 0.25 m/s interpolated), and Selberg's formula within 3 % of it (its
    stated accuracy for well-separated frequencies; measured 0.7 %). About 77 m/s: far
    above any operating wind."""
    exact = _theodorsen_determinant()
    res = FL.flutter_analysis(
        2 * np.pi * np.array([F_V, F_T]), np.zeros(2), _section_integrals(), np.arange(40.0, 120.0, 0.25),
        FD.flat_plate(),
    )  # fmt: skip
    selberg = FL.selberg_speed(B, F_V, F_T, MASS, INERTIA)
    print(f"flutter: p-k {res.critical_speed:.2f} m/s, Theodorsen {exact:.2f} m/s, Selberg {selberg:.2f} m/s")
    assert res.critical_speed == pytest.approx(exact, rel=0.01)
    assert selberg == pytest.approx(exact, rel=0.03)
    assert 70.0 < exact < 85.0


def test_divergence_of_the_bridge_is_the_section_s_closed_form():
    """The default bridge's static divergence (flat plate) against the section's closed
    form sqrt(k_alpha / (1/2 rho B^2 C_M')), C_M' = pi/2, k_alpha = I omega_t^2 of its
    first symmetric torsional mode: within 2 % (the mode's shape and the cables' share of
    its inertia, which the section lumps)."""
    from bridgesim.bridge import structure

    model = structure.build()
    integrals = FL.shape_integrals(model)
    u_div = FL.divergence_speed(model.omega, integrals, FD.flat_plate())
    closed = np.sqrt(INERTIA * (2 * np.pi * F_T) ** 2 / (0.5 * P.AIR_DENSITY * B**2 * np.pi / 2))
    print(f"divergence: modes {u_div:.2f} m/s, section {closed:.2f} m/s")
    assert u_div == pytest.approx(closed, rel=0.02)


def test_traffic_mass_is_the_lanes_mass_moving_with_the_deck():
    """A lane of mass mu at y over a stretch adds int mu (h_j - y a_j)(h_k - y a_k) + mu p_j p_k
    dx, here by the trapezoid rule on a 0.05 m grid (1e-6 relative: the quadrature's error
    at the stretch's ends)."""
    from bridgesim.bridge import structure

    model = structure.build()
    lanes = [(-6.625, 600.0, 800.0, 1900.0), (2.875, 400.0, 0.0, P.DECK_LENGTH_M)]
    added = FL.traffic_mass(model, lanes)
    expected = np.zeros_like(added)
    for y, mu, x0, x1 in lanes:
        x = np.linspace(x0, x1, int((x1 - x0) / 0.05) + 1)
        h, p, a = model.shapes(x)
        v = h - y * a
        w = np.full(x.size, x[1] - x[0])
        w[[0, -1]] *= 0.5
        expected += mu * (v.T @ (w[:, None] * v) + p.T @ (w[:, None] * p))
    np.testing.assert_allclose(added, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


def _write(tmp_path, text):
    path = tmp_path / "derivatives.csv"
    path.write_text(text)
    return path


def test_measured_derivatives_are_read_and_interpolated(tmp_path):
    """A file in this project's signs is read with its reference and interpolated in
    reduced velocity; names it does not give are zero; above its highest reduced velocity
    the forces keep their quasi-steady form (K^2 H3 and K H1 held); below its lowest it is
    refused."""
    text = "# reference: a test section\nreduced_velocity,H1,H3,A2\n2,-1.0,1.0,-0.1\n10,-5.0,9.0,-0.3\n"
    path = _write(tmp_path, text)
    d = FD.read_csv(path)
    assert d.source == "a test section"
    v = d.at(2 * np.pi / 6.0)
    assert set(v) == set(FD.NAMES)
    assert v["H1"] == pytest.approx(-3.0) and v["H3"] == pytest.approx(5.0) and v["A2"] == pytest.approx(-0.2)
    assert v["A1"] == 0.0 and v["P1"] == 0.0
    slow = d.at(2 * np.pi / 20.0)  # V_r 20, twice the highest: K half of its K
    assert slow["H3"] == pytest.approx(9.0 * 4) and slow["H1"] == pytest.approx(-5.0 * 2)
    with pytest.raises(FD.DerivativesError, match="below the derivatives' range"):
        d.at(2 * np.pi / 1.0)


def test_a_measured_set_runs_through_flutter_and_buffeting_as_its_closed_form(tmp_path, greatbelt_20):
    """The flat plate's own values written to a CSV file at 400 reduced velocities (0.3 to
    300, every name) and read back: the section's flutter speed within 0.5 % of the closed
    form's and the bridge's buffeting RMS at 20 m/s within 1 % (linear interpolation
    between the points, and the held quasi-steady form above V_r 300, where C(k) is 1 to
    1 %)."""
    from bridgesim.bridge.buffeting import UnsteadyForces

    vr = np.geomspace(0.3, 300.0, 400)
    rows = [FD.flat_plate_values(2 * np.pi / v) for v in vr]
    lines = ["# reference: the flat plate, tabulated", "reduced_velocity," + ",".join(FD.NAMES)]
    lines += [f"{v:.17g}," + ",".join(f"{float(r[n]):.17g}" for n in FD.NAMES) for v, r in zip(vr, rows)]
    tabulated = FD.read_csv(_write(tmp_path, "\n".join(lines) + "\n"))
    winds = np.arange(40.0, 120.0, 0.25)
    omega = 2 * np.pi * np.array([F_V, F_T])
    exact = FL.flutter_analysis(omega, np.zeros(2), _section_integrals(), winds, FD.flat_plate())
    read = FL.flutter_analysis(omega, np.zeros(2), _section_integrals(), winds, tabulated)
    assert read.critical_speed == pytest.approx(exact.critical_speed, rel=0.005)
    _, _, run = greatbelt_20
    a = run(UnsteadyForces(derivatives=FD.flat_plate()))
    b = run(UnsteadyForces(derivatives=tabulated))
    for c in ("h", "p", "alpha"):
        assert b.rms[c][0] == pytest.approx(a.rms[c][0], rel=0.01), c


def test_a_wind_grid_that_starts_past_flutter_is_refused():
    """A branch already undamped at the lowest wind: no crossing to find, so the analysis
    says flutter lies at or below it rather than reporting none."""
    with pytest.raises(FL.FlutterError, match="already undamped at the lowest wind speed 80"):
        FL.flutter_analysis(
            2 * np.pi * np.array([F_V, F_T]), np.zeros(2), _section_integrals(), np.arange(80.0, 90.0, 2.0),
            FD.flat_plate(),
        )  # fmt: skip


@pytest.mark.parametrize(
    "text, match",
    [
        ("reduced_velocity,H1\n2,-1\n3,-2\n", "reference"),
        ("# reference: r\nreduced_velocity,H9\n2,1\n3,2\n", "unknown column"),
        ("# reference: r\nreduced_velocity,H1\n2,-1\n3,x\n", "row 2: 'x' is not a finite number"),
        ("# reference: r\nreduced_velocity,H1\n3,-1\n2,-2\n", "increase"),
        ("# reference: r\nreduced_velocity,H1\n2,1\n3,2\n", "heave damping"),
        ("# reference: r\nreduced_velocity,H1\n2,-1\n", "at least two"),
    ],
)
def test_bad_derivative_files_are_refused_naming_the_fault(tmp_path, text, match):
    with pytest.raises(FD.DerivativesError, match=match):
        FD.read_csv(_write(tmp_path, text))


def test_a_jam_is_every_lane_at_the_jam_density_times_the_mean_mass():
    """Each lane of a jam weighs (sum s_c m_c) / (sum s_c (l_c + gap)) per metre over the
    class shares s_c, masses m_c and lengths l_c of the built vehicle models and SUMO's
    standstill gap, over the whole deck, at the lane centres of the loaded directions."""
    from bridgesim.traffic.traffic_states import jam_lane_masses
    from bridgesim.vehicles.models import build

    models = {c: build(c) for c in P.CLASS_SHARES}
    mass = sum(s * models[c].mass_kg for c, s in P.CLASS_SHARES.items())
    spacing = sum(s * (models[c].length + P.WIEDEMANN_STANDSTILL_GAP_M) for c, s in P.CLASS_SHARES.items())
    lanes = jam_lane_masses(directions=("westbound",))
    assert [y for y, *_ in lanes] == list(P.LANE_CENTRE_Y_M[1])
    for _, mu, x0, x1 in lanes:
        assert mu == pytest.approx(mass / spacing, rel=1e-12)
        assert (x0, x1) == (0.0, P.DECK_LENGTH_M)


def test_a_recorded_run_s_traffic_is_its_vehicles_on_the_deck(smoke_study):
    """The smoke study's T run at t = 20 s: one lane mass per vehicle on the deck, each its
    class's mass over its length (so the masses add up to the vehicles'), inside the deck,
    at a lane centre."""
    from bridgesim.analysis.flutter import recorded_lane_masses
    from bridgesim.results.tables import read_table
    from bridgesim.vehicles.models import build

    out, _ = smoke_study
    runs = read_table(out, "runs")
    case = int(runs["case"].iloc[0])
    lanes = recorded_lane_masses(out, case, "T", 0, 20.0)
    vehicles = read_table(out, "vehicles", case=case, scenario="T", realisation=0)
    at = vehicles[vehicles["t"] == 20.0]
    assert 0 < len(lanes) <= len(at)
    centres = {y for side in P.LANE_CENTRE_Y_M for y in side}
    models = {c: build(c) for c in P.VEHICLE_CLASSES}
    whole = 0
    for y, mu, x0, x1 in lanes:
        assert y in centres and 0.0 <= x0 < x1 <= P.DECK_LENGTH_M
        for m in models.values():  # a vehicle wholly on the deck: its class's length and mass
            if abs((x1 - x0) - m.length) < 1e-9 and abs(mu * (x1 - x0) - m.mass_kg) < 1e-6 * m.mass_kg:
                whole += 1
                break
    assert whole >= len(lanes) - 4  # at most a vehicle at each deck end and direction is cut


@pytest.fixture(scope="module")
def greatbelt_20():
    """The default bridge at 20 m/s in the frequency domain on a coarse grid (35 wind points,
    a thinned frequency grid: the comparisons are path against path on the same grid)."""
    from bridgesim.bridge import structure
    from bridgesim.bridge.aero import DeckAerodynamics
    from bridgesim.bridge.buffeting import buffeting_response, frequency_grid

    model = structure.build()
    aero = DeckAerodynamics(linearised=True)
    f = frequency_grid(model, n_log=300, per_mode=40)

    def run(unsteady=None):
        return buffeting_response(model, 20.0, aero=aero, n_wind_points=35, f=f, unsteady=unsteady)

    return model, aero, run


def test_the_unsteady_path_with_quasi_steady_derivatives_is_the_quasi_steady_solver(greatbelt_20):
    """The frequency-domain solver's unsteady path, its self-excited forces rebuilt at each
    frequency from flutter derivatives, given the quasi-steady forces written as
    derivatives (flutter_derivatives.quasi_steady): the quasi-steady solver's spectra, to
    round-off (1e-10 relative). This checks the derivatives' form, the modal integrals and
    the per-frequency solve against the quasi-steady path written independently."""
    from bridgesim.bridge.buffeting import UnsteadyForces

    _, aero, run = greatbelt_20
    qs = run()
    us = run(UnsteadyForces(derivatives=FD.quasi_steady(aero.c0, aero.c1, aero.params.reference_offsets)))
    for c in ("h", "p", "alpha"):
        np.testing.assert_allclose(us.rms[c], qs.rms[c], rtol=1e-10)
        np.testing.assert_allclose(us.psd[c], qs.psd[c], rtol=1e-8, atol=1e-12 * qs.psd[c].max())


def _spectrum_ratio_at_first(model, kind: str, component: str, result, base):
    """At the frequency of the grid nearest the first mode of ``kind``: the spectrum of
    ``component`` in ``result`` over that in ``base``, and Liepmann's |chi|^2 there (20 m/s)."""
    f_mode = model.f_hz[list(model.kind).index(kind)]
    i = int(np.argmin(np.abs(base.f - f_mode)))
    chi2 = FD.liepmann_admittance(base.f[i], 20.0, P.DECK_WIDTH_M)
    return result.psd[component][i, 0] / base.psd[component][i, 0], chi2


def test_liepmann_s_admittance_is_one_in_slow_gusts_and_cuts_the_lift_s_fast_ones(greatbelt_20):
    """With Liepmann's admittance on lift and moment, the spectra are the quasi-steady ones
    times 1 / (1 + 2 pi k) where lift and moment drive them: at the lowest frequency
    (1e-4 Hz, |chi|^2 = 0.997) the vertical and torsional spectra are the quasi-steady ones
    times |chi|^2 within 0.1 %; at the first torsional
    mode's frequency the twist's spectrum falls by |chi|^2 within 5 % (the modes' coupling
    through the drag, which keeps its own); the lateral RMS, drag-driven, moves by under 2 %."""
    from bridgesim.bridge.buffeting import UnsteadyForces

    model, _, run = greatbelt_20
    qs = run()
    ad = run(UnsteadyForces(admittance="liepmann"))
    chi2_low = FD.liepmann_admittance(qs.f[0], 20.0, P.DECK_WIDTH_M)
    for c in ("h", "alpha"):
        assert ad.psd[c][0, 0] / qs.psd[c][0, 0] == pytest.approx(chi2_low, rel=1e-3)
    ratio, chi2 = _spectrum_ratio_at_first(model, "torsional", "alpha", ad, qs)
    assert ratio == pytest.approx(chi2, rel=0.05)
    assert ad.rms["p"][0] / qs.rms["p"][0] == pytest.approx(1.0, abs=0.02)
    print({c: round(float(ad.rms[c][0] / qs.rms[c][0]), 3) for c in ("h", "p", "alpha")})


def test_the_drag_s_admittance_cuts_the_lateral_spectrum_by_liepmann_s(greatbelt_20):
    """The drag through Liepmann's admittance as well (the other end of the drag's band):
    at the first lateral mode's frequency the lateral spectrum is the drag-quasi-steady
    one times |chi|^2 within 5 % (the lateral modes' torsional content keeps its own
    path); the vertical RMS moves by under 1 %, since the drag barely drives it."""
    from bridgesim.bridge.buffeting import UnsteadyForces

    model, _, run = greatbelt_20
    lift = run(UnsteadyForces(admittance="liepmann"))
    both = run(UnsteadyForces(admittance="liepmann", drag_admittance="liepmann"))
    ratio, chi2 = _spectrum_ratio_at_first(model, "lateral", "p", both, lift)
    assert ratio == pytest.approx(chi2, rel=0.05)
    assert both.rms["h"][0] / lift.rms["h"][0] == pytest.approx(1.0, abs=0.01)
    print({c: round(float(both.rms[c][0] / lift.rms[c][0]), 3) for c in ("h", "p", "alpha")})


@pytest.mark.parametrize("U, what", [(95.0, "divergence at 90"), (110.0, "divergence at 90")])
def test_the_unsteady_solver_refuses_a_wind_past_divergence_or_flutter(greatbelt_20, U, what):
    """Between the flat plate's divergence (90.2 m/s) and its flutter (102 m/s) the deck is
    statically unstable, which a damping check alone would miss: refused, naming it."""
    from bridgesim.bridge.buffeting import BuffetingError, UnsteadyForces, buffeting_response

    model, aero, _ = greatbelt_20
    with pytest.raises(BuffetingError, match=what):
        buffeting_response(model, U, aero=aero, n_wind_points=35, unsteady=UnsteadyForces(FD.flat_plate()))


def test_the_scaled_flat_plate_is_the_plate_times_the_section_s_slopes_with_quasi_steady_drag():
    """Its lift and moment derivatives are the plate's times C_L' / 2 pi and C_M' / (pi/2)
    of the section (with the drag's quasi-steady share of the lift's damping), the rest the
    quasi-steady set's, to round-off; at high reduced velocity its slopes tend to the
    section's quasi-steady ones (within F - 1)."""
    from bridgesim.bridge.aero import DeckAerodynamics

    aero = DeckAerodynamics(linearised=True)
    c0, c1, off = aero.c0, aero.c1, aero.params.reference_offsets
    K = 0.4
    scaled = FD.scaled_flat_plate_values(K, c0, c1, off)
    plate = FD.flat_plate_values(K)
    qs = FD.quasi_steady_values(K, c0, c1, off)
    drag = {"H1": -c0[0] / K, "H2": c0[0] * off[0] / K}  # the drag's share of the lift's damping
    for i in range(1, 5):
        extra = drag.get(f"H{i}", 0.0)
        assert scaled[f"H{i}"] == pytest.approx(c1[1] / (2 * np.pi) * plate[f"H{i}"] + extra, rel=1e-14)
        assert scaled[f"A{i}"] == pytest.approx(c1[2] / (np.pi / 2) * plate[f"A{i}"], rel=1e-14)
    for name in ("P1", "P2", "P3", "P5", "H5", "A5"):
        assert scaled[name] == qs[name]
    K = 2 * np.pi / 1000.0
    scaled, qs = FD.scaled_flat_plate_values(K, c0, c1, off), FD.quasi_steady_values(K, c0, c1, off)
    assert K**2 * scaled["H3"] == pytest.approx(K**2 * qs["H3"], rel=0.006)
    assert K**2 * scaled["A3"] == pytest.approx(K**2 * qs["A3"], rel=0.006)


def test_roger_s_form_fits_the_quasi_steady_set_exactly_and_the_plate_as_lags_are_added():
    """Roger's rational functions hold the quasi-steady set exactly (it is a polynomial in
    iK: 1e-12); the flat plate, over K = 0.05-3, within 2 % with R. T. Jones's two lags
    (0.091 and 0.6 in K; his approximation of C(k) itself is within 1.5 %), and its error
    falls as lags are added and chosen: 2 lags below Jones's, 3 lags below 0.2 %."""
    from bridgesim.bridge.aero import DeckAerodynamics

    K = np.geomspace(0.05, 3.0, 60)
    aero = DeckAerodynamics(linearised=True)
    qs = FD.rational_fit(FD.quasi_steady(aero.c0, aero.c1, aero.params.reference_offsets), K, lags=[0.3])
    assert max(qs.error.values()) < 1e-12
    plate = FD.flat_plate()
    jones = max(FD.rational_fit(plate, K, lags=[0.091, 0.6]).error.values())
    two = FD.rational_fit(plate, K, n_lags=2)
    three = FD.rational_fit(plate, K, n_lags=3)
    print(f"largest error: Jones's lags {jones:.4f}, 2 lags {max(two.error.values()):.4f}, 3 lags "
          f"{max(three.error.values()):.5f} (lags {three.lags})")  # fmt: skip
    assert jones < 0.02
    assert max(two.error.values()) <= jones
    assert max(three.error.values()) < 0.002
    pair = ("M", "alpha")
    exact = np.array([k * k * (v["A3"] + 1j * v["A2"]) for k, v in ((k, plate.at(k)) for k in K)])
    assert np.abs(three.evaluate(pair, K) - exact).max() <= three.error[pair] * np.abs(exact).max() * (1 + 1e-9)


@pytest.mark.parametrize("kwargs, match", [(dict(lags=[-1.0]), "positive"), (dict(n_lags=9), "1-6")])
def test_a_bad_fit_is_refused(kwargs, match):
    with pytest.raises(FD.DerivativesError, match=match):
        FD.rational_fit(FD.flat_plate(), np.geomspace(0.1, 2, 10), **kwargs)
