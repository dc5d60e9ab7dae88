"""Vehicle models against static targets, frequency bands, transfer functions, closed forms."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.vehicles import models as V


@pytest.fixture(scope="module")
def fleet():
    return V.default_fleet()


def test_dof_layout(fleet):
    for name in ("car", "van", "bus"):
        assert fleet[name].n_dof == 7 and fleet[name].n_wheels == 4
    for name in ("truck_loaded", "truck_unloaded"):
        assert fleet[name].n_dof == 14 and fleet[name].n_wheels == 10


def test_static_loads_sum_to_weight_and_meet_targets(fleet):
    targets = {"car": (0.55, 0.45), "van": (0.5, 0.5), "bus": (0.35, 0.65)}
    for name, m in fleet.items():
        loads = m.static_axle_loads()
        weight = sum(b["mass"] for b in m.params["bodies"]) + 2 * sum(a["m_u"] for a in m.params["axles"])
        assert m.mass_kg == pytest.approx(weight)
        assert loads.sum() == pytest.approx(weight, rel=1e-10), name
        if name in targets:
            np.testing.assert_allclose(loads / weight, targets[name], rtol=0.05)
        else:
            groups = m.group_loads()
            for g, t in zip(("steer", "drive", "tridem"), P.TRUCK_AXLE_TARGETS_KG[name]):
                assert groups[g] == pytest.approx(t, rel=0.05), (name, g)
            # the load-sharing tridem carries its load equally on its three axles
            np.testing.assert_allclose(loads[2:], loads[2], rtol=1e-9)
    assert fleet["truck_loaded"].static_axle_loads().sum() < 40_000  # EU 5-axle limit
    assert fleet["truck_loaded"].group_loads()["drive"] <= 11_500 * 1.01


def test_static_equilibrium_on_an_uneven_road(fleet):
    """On any road heights the tyre forces still carry the weight, and the body follows."""
    rng = np.random.default_rng(0)
    for m in fleet.values():
        r = rng.normal(0, 0.01, m.n_wheels)
        u = m.static_state(r)
        f = m.contact_forces(u, 0 * u, r, 0 * r)
        weight = sum(b["mass"] for b in m.params["bodies"]) + 2 * sum(a["m_u"] for a in m.params["axles"])
        assert f.sum() == pytest.approx(weight * P.GRAVITY, rel=1e-10)
        assert np.allclose(m.K @ u, m.gravity_load + m.tyre_input(r, 0 * r))


def _first(f, kinds, kind):
    return min(fi for fi, k in zip(f, kinds) if k == kind)


def test_frequencies_inside_the_reference_bands(fleet):
    """Body bounce and wheel hop of every class inside the ranges of
    parameters.VEHICLE_FREQUENCY_BANDS_HZ (sources there); the tractor and the semitrailer
    of the articulated trucks each in their own band; pitch and roll of the single-body
    classes and the laden truck in the bounce band."""
    bands = P.VEHICLE_FREQUENCY_BANDS_HZ
    for name, m in fleet.items():
        table = m.mode_table()
        heavy = name in ("bus", "truck_loaded", "truck_unloaded")
        lo, hi = bands["wheel_hop_heavy" if heavy else "wheel_hop_light"]
        hop = [r["f_hz"] for r in table if r["kind"] == "wheel hop"]
        assert len(hop) == m.n_wheels and lo <= min(hop) and max(hop) <= hi, (name, hop)
        for part in sorted({r["part"] for r in table} - {"wheels"}):
            bounce = min(r["f_hz"] for r in table if r["kind"] == "bounce" and r["part"] == part)
            lo, hi = bands[
                "empty_semitrailer_bounce" if (name, part) == ("truck_unloaded", "body 1") else "body_bounce"
            ]
            assert lo <= bounce <= hi, (name, part, bounce)
        if name != "truck_unloaded":  # its light trailer pitches and rolls faster (printed below)
            for kind in ("pitch", "roll"):
                assert 1.0 <= _first([r["f_hz"] for r in table], [r["kind"] for r in table], kind) <= 2.0, (name, kind)
    print(
        "truck_unloaded modes:",
        [(round(r["f_hz"], 2), r["kind"], r["part"]) for r in fleet["truck_unloaded"].mode_table()],
    )


@pytest.mark.parametrize("name,wavelength", [("car", 15.0), ("car", 2.5), ("truck_loaded", 18.0), ("bus", 2.2)])
def test_steady_state_on_a_sinusoidal_road_matches_the_transfer_function(fleet, name, wavelength):
    """At 25 m/s on r = A sin(2 pi x / lambda), every wheel sees the same harmonic delayed by
    its distance behind the front. The steady-state amplitude of every DOF from Newmark
    integration (dt = 1 ms, period error (omega dt)^2/12 < 1e-3) must equal
    |(K - w^2 M + i w C)^-1 B_t (k_t + i w c_t) e^(-i w d/v)| A within 1 %."""
    m = fleet[name]
    v, A = 25.0, 0.01
    omega = 2 * np.pi * v / wavelength
    dt, t_end = 1e-3, 30.0
    t = np.arange(0, t_end, dt)
    delay = m.wheel_behind_front / v
    r = A * np.sin(omega * (t[:, None] - delay[None, :]))
    rd = A * omega * np.cos(omega * (t[:, None] - delay[None, :]))
    force = m.gravity_load[None, :] + np.stack([m.tyre_input(r[k], rd[k]) for k in range(t.size)])
    u0 = m.static_state(r[0])
    u, _ = V.newmark(m.M, m.C, m.K, force, u0, np.zeros(m.n_dof), dt)
    steady = u[t > t_end - 3 * 2 * np.pi / omega - 1.0] - m.static_state()
    amp_td = 0.5 * (steady.max(axis=0) - steady.min(axis=0))
    rhat = np.zeros(m.n_dof, dtype=complex)
    np.add.at(rhat, m.wheel_dof, (m.k_t + 1j * omega * m.c_t) * A * np.exp(-1j * omega * delay))
    amp_fd = np.abs(np.linalg.solve(m.K - omega**2 * m.M + 1j * omega * m.C, rhat))
    big = amp_fd > 0.05 * amp_fd.max()  # DOFs a symmetric input leaves at ~0 (roll) are skipped
    np.testing.assert_allclose(amp_td[big], amp_fd[big], rtol=0.01)


def test_free_decay_of_a_wheel_station_matches_the_closed_form(fleet):
    """Wheel mass on suspension + tyre with the body held: x = x0 e^(-z w t)(cos wd t +
    z w / wd sin wd t). Newmark at dt = 1e-4 s (period error 5e-7) to 1e-4 of x0."""
    axle = fleet["car"].params["axles"][0]
    m_w, k = axle["m_u"], axle["k_s"] + axle["k_t"]
    c = axle["c_s"] + P.TYRE_DAMPING
    wn = np.sqrt(k / m_w)
    z = c / (2 * np.sqrt(k * m_w))
    wd = wn * np.sqrt(1 - z**2)
    dt = 1e-4
    t = np.arange(0, 0.5, dt)
    u, _ = V.newmark(
        np.array([[m_w]]),
        np.array([[c]]),
        np.array([[k]]),
        np.zeros((t.size, 1)),
        np.array([0.01]),
        np.array([0.0]),
        dt,
    )
    exact = 0.01 * np.exp(-z * wn * t) * (np.cos(wd * t) + z * wn / wd * np.sin(wd * t))
    assert np.max(np.abs(u[:, 0] - exact)) < 1e-4 * 0.01
    assert 9.0 < wn / (2 * np.pi) < 13.0


def test_sampled_unsprung_masses_have_the_stated_mean_and_sd(fleet):
    """Uniform on mu(1 +- sqrt(3) 0.05): mean within 4 standard errors, sd within 3 %
    (the sd of a uniform sample of 20,000 has relative error 1/sqrt(2.5 n) ~ 0.5 %)."""
    m = fleet["truck_loaded"]
    n = 20_000
    s = V.sample_unsprung_masses(m, n, np.random.default_rng(7))
    mean = np.array([a["m_u"] for a in m.params["axles"]])
    assert np.all(np.abs(s.mean(axis=0) - mean) < 4 * 0.05 * mean / np.sqrt(n))
    np.testing.assert_allclose(s.std(axis=0) / mean, 0.05, rtol=0.03)
    assert np.all(s.min(axis=0) >= mean * (1 - np.sqrt(3) * 0.05))
    assert np.all(s.max(axis=0) <= mean * (1 + np.sqrt(3) * 0.05))
    varied = m.with_unsprung_masses(s[0])
    assert varied.static_axle_loads().sum() == pytest.approx(
        sum(b["mass"] for b in m.params["bodies"]) + 2 * s[0].sum(), rel=1e-10
    )


def test_sampled_suspension_parameters_vary_as_stated(fleet):
    """Optional sampling of k_s, c_s, k_t: uniform with the given relative sd, the base set
    untouched, and the sampled vehicle still valid and in static equilibrium."""
    rng = np.random.default_rng(11)
    base = fleet["car"].params
    ks = np.array([V.sample_parameters(base, rng, 0.1)["axles"][0]["k_s"] for _ in range(4000)])
    mean = base["axles"][0]["k_s"]
    assert abs(ks.mean() / mean - 1) < 4 * 0.1 / np.sqrt(ks.size)
    assert ks.std() / mean == pytest.approx(0.1, rel=0.05)
    assert base["axles"][0]["k_s"] == P.VEHICLE_MODELS["car"]["axles"][0]["k_s"]
    m = V.build("car", V.sample_parameters(base, rng, 0.1), place_cg=False)
    assert m.static_axle_loads().sum() == pytest.approx(m.mass_kg, rel=1e-10)


def test_invalid_parameters_are_rejected():
    base = P.VEHICLE_MODELS["car"]

    def broken(edit):
        p = copy.deepcopy(base)
        edit(p)
        return p

    cases = [
        (lambda p: p["bodies"][0].update(mass=0.0), "mass must be positive"),
        (lambda p: p["bodies"][0].update(I_roll=-5.0), "I_roll must be positive"),
        (lambda p: p["axles"][0].update(m_u=-1.0), "m_u must be positive"),
        (lambda p: p["axles"][1].update(x=7.0), "outside the vehicle"),
        (lambda p: p["axles"][0].update(c_s=-10.0), "must not be negative"),
        (lambda p: p["axles"].pop(), "at least two axles"),
    ]
    for edit, needle in cases:
        with pytest.raises(V.VehicleError, match=needle):
            V.build("car", broken(edit))
    truck = copy.deepcopy(P.VEHICLE_MODELS["truck_loaded"])
    truck["kingpin"] = 20.0
    with pytest.raises(V.VehicleError, match="kingpin"):
        V.build("truck_loaded", truck)
    with pytest.raises(V.VehicleError, match="unknown vehicle class"):
        V.build("tractor")
    # both axles at one point leave pitch without stiffness: K is not positive definite
    p = copy.deepcopy(base)
    p["axles"][1]["x"] = p["axles"][0]["x"]
    p["bodies"][0]["cg"] = 2.0
    with pytest.raises(V.VehicleError, match="not positive definite"):
        V.build("car", p, place_cg=False)
