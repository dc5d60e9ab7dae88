"""The multi-rate deck step (``solver.deck_aero_step = "multirate"``) against the substep one
and against itself on finer steps.

What the scheme changes (bridgesim.solver.kernel, docs/architecture.md "Numerical scheme"):
the still deck's forces are taken at the turbulence record's samples and interpolated, the
deck motion's part enters through derivatives linearised about the mean state, and what
the turbulence changes in those derivatives is taken explicitly. Three checks that can
fail independently: in the linearised model the two schemes solve the same equations (so
they agree to round-off); the step converges at Newmark's second order; and in the
non-linear model it stays within a small distance of the substep scheme, whose remaining
difference (second order in the deck's motion) the default study's statistics bound
(docs/multirate.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bridgesim import parameters as P

ROOT = Path(__file__).resolve().parent.parent

#: a cheap W run: 135 wind points, a static start, the record from t = 0
POINTS = 135


def w_scenario(duration_s: float, step: str, linearised: bool = False, **solver):
    from bridgesim.config import load_scenario

    over = {
        "duration_s": duration_s,
        "scenarios": ["W"],
        "turbulence": {"n_points": POINTS},
        "aero": {"linearised": linearised},
        "solver": {"run_up_s": 0.0, "start": "static", "deck_aero_step": step, **solver},
    }
    return load_scenario(ROOT / "scenarios" / "case3.toml", over)


def midspan(sc, name: str = "W"):
    from bridgesim.studies.realisation import run_realisation

    res = run_realisation(sc, name, 0)
    return {c: res.response_at(P.MIDSPAN_X_M, c)[1] for c in ("h", "p", "alpha")}


def test_linearised_forces_give_the_substep_scheme_to_round_off():
    """With linearised forces the still deck's forces are linear in the turbulence (so
    interpolating them equals interpolating the turbulence) and the derivatives are the same
    in every flow (nothing is explicit): the two schemes are one set of equations, solved in
    another order. With the iterated coupling, agreement within 1e-9 of each record's RMS
    (measured: 5e-12) checks the modal aeroelastic matrices term by term and the still
    deck's sampling; the mean state cancels from linear forces, so it is checked by the
    non-linear tests below. The staggered coupling (the default) solves those equations
    directly (docs/staggered.md): against the substep scheme's fixed point at a tolerance
    of 1e-14, within the same 1e-9 of the RMS (measured 3.3e-10, which is where that
    reference stops: 1e-14 of the largest modal coordinate, the static sag of about 2.7e3
    in mode 1, is 2e-10 of h's RMS; the fixed point at the default tolerance is 5e-7 off
    the direct solve)."""
    a = midspan(w_scenario(20.0, "substep", linearised=True, coupling="iterated"))
    b = midspan(w_scenario(20.0, "multirate", linearised=True, coupling="iterated"))
    for c in a:
        assert np.max(np.abs(a[c] - b[c])) <= 1e-9 * np.std(a[c]), c
    tight = midspan(w_scenario(20.0, "substep", linearised=True, coupling="iterated", tolerance=1e-14))
    direct = midspan(w_scenario(20.0, "multirate", linearised=True, coupling="staggered"))
    for c in a:
        assert np.max(np.abs(direct[c] - tight[c])) <= 1e-9 * np.std(tight[c]), c


def test_non_linear_forces_stay_close_to_the_substep_scheme():
    """The non-linear forces over 20 s from the static start: h and alpha within 1 % of
    their RMS (measured 0.05 % and 0.13 %), p within 2 % of its largest value (measured
    0.9 %).

    p is held to its extreme, not its RMS: the schemes differ in how the turbulence between
    its samples enters. The substep scheme takes the forces of linearly interpolated
    turbulence, whose variance between samples is below the record's, so the mean of the
    forces' quadratic part (chiefly the lift turned into drag by the inflow angle,
    -rho B C_L' w^2 / 2) is smaller there; the multi-rate step interpolates the forces of
    the samples themselves. That moves the lateral mean by about 1 % within a few
    minutes, a large share of a lateral response still building up from rest (17 % of
    p's 20 s RMS), and 0.2 % of the default study's lateral extremes (docs/multirate.md)."""
    # the scheme the figures were measured in (docs/multirate.md): the iterated coupling
    a = midspan(w_scenario(20.0, "substep", coupling="iterated"))
    b = midspan(w_scenario(20.0, "multirate", coupling="iterated"))
    for c in ("h", "alpha"):
        diff = np.max(np.abs(a[c] - b[c]))
        assert diff <= 0.01 * np.std(a[c]), (c, diff / np.std(a[c]))
    diff = np.max(np.abs(a["p"] - b["p"]))
    assert diff <= 0.02 * np.max(np.abs(a["p"])), diff / np.max(np.abs(a["p"]))


def test_the_loads_are_exact_to_first_order_in_the_motion_and_nearly_to_second():
    """At a sample of the record, the multi-rate loads (still deck, mean-wind derivatives
    projected, the turbulence's change of the derivatives and the mean-wind second-order
    terms of the kernel's own step, in the kernel's formulas; the kernel's wiring of them is
    the run-level tests') against the full quasi-steady loads of the substep
    scheme (bridgesim.solver.static_start.deck_aero_modal_forces), for the deck's motion
    from the mean state scaled by eps = 1, 1/2, 1/4. The difference falls as eps^2 (fitted
    rates 1.8-2.2; measured 1.96, 1.98): every first-order term is exact (a missing one
    gives a rate near 1). What is left of second order is the turbulence's change of the
    second-order coefficients: the mean-wind second-order terms take at least 90 % of the
    remainder without them (measured 98 %: 0.0074 against 0.35)."""
    from bridgesim.bridge import aero as A
    from bridgesim.solver import static_start
    from bridgesim.solver.kernel import _second_order_forces
    from bridgesim.studies.realisation import NoTraffic, build_run, integrate, prepare_inputs

    sc = w_scenario(20.0, "multirate")
    inputs = prepare_inputs(sc, "W", 0)
    run = build_run(inputs, 1)
    integrate(run, NoTraffic(sc.traffic.dt_s), inputs)
    w, (Wh, Wp, Wa), wt = run._wind, run.wind_shapes, run.wweights
    col = run.wind_column()
    u, ww = (np.ascontiguousarray(a[:, col]) for a in (run.wind_u, run.wind_w))
    pr, tb = run.aero.params, run.aero.table

    def modal(D, L, M):
        return Wh.T @ (wt * L) + Wp.T @ (wt * D) + Wa.T @ (wt * M)

    still = modal(*run.aero.forces(run.U, u, ww, 0 * u, 0 * u, w.alpha_ref, 0 * u))
    J = np.zeros((u.size, 3, 4))
    A.motion_jacobian(run.U, u, ww, w.alpha_ref, pr.air_density, pr.width_m, *pr.reference_offsets,
                      pr.static_angle_rad, tb.alpha_rad, tb.C_D, tb.C_L, tb.C_M, J)  # fmt: skip
    dJ = J - np.moveaxis(w.J_mean, -1, 0)

    def multirate(q, qd, second_order=True):
        m = np.stack([Wa @ (q - w.q_ref), Wp @ qd, Wh @ qd, Wa @ qd])  # (4, points)
        F = np.einsum("kij,jk->ik", dJ, m)
        if second_order:
            _second_order_forces.py_func(w, *m, True, F)
        return still + w.C_q @ qd + w.K_q @ (q - w.q_ref) + modal(*F)

    errors, without = [], []
    for eps in (1.0, 0.5, 0.25):
        q, qd = w.q_ref + eps * (run.q - w.q_ref), eps * run.qd
        full = static_start.deck_aero_modal_forces(run, q, qd, turbulence=True)
        errors.append(np.linalg.norm(full - multirate(q, qd)))
        without.append(np.linalg.norm(full - multirate(q, qd, second_order=False)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("errors", errors, "rates", rates, "without the second-order terms", without)
    assert np.all((rates > 1.8) & (rates < 2.2)), (errors, rates)
    assert errors[0] <= 0.1 * without[0], (errors, without)


@pytest.mark.verify
def test_multirate_step_converges_at_second_order():
    """Halving the structural step from 0.02 to 0.0025 s, the largest change of the
    midspan records between successive steps falls with the step squared: the fitted rates
    of successive changes lie within 1.7-2.3 (Newmark's average acceleration is second
    order; the still deck's forces are the same piecewise-linear function of time at every
    step, and the explicit terms use the state extrapolated to second order, so a
    first-order treatment would show a rate near 1). Successive changes rather than errors
    against the finest step, whose own error would bias the last rate up by ~0.4."""
    records = [midspan(w_scenario(10.0, "multirate", dt_s=dt)) for dt in (0.02, 0.01, 0.005, 0.0025)]
    for c in ("h", "p", "alpha"):
        changes = np.array([np.max(np.abs(b[c] - a[c])) for a, b in zip(records[:-1], records[1:])])
        rates = np.log2(changes[:-1] / changes[1:])
        print(c, "changes", changes, "rates", rates)
        assert np.all((rates > 1.7) & (rates < 2.3)), (c, changes, rates)


@pytest.mark.parametrize("linearised", [False, True], ids=["non-linear", "linearised"])
def test_the_lateral_mean_moves_by_the_variance_that_interpolation_removes(linearised):
    """Why the lateral mean differs between the schemes (docs/multirate.md): the substep
    scheme takes the still deck's forces of linearly interpolated turbulence, whose variance
    between samples is below the record's, and the drag's largest curvature in the
    turbulence is concave (the lift turned into drag by the inflow angle, -rho B C_L' w^2 / 2),
    so its mean lateral load between samples exceeds the mean at the samples, which the
    multi-rate step interpolates. Over 300 s of Case 3's record the most lateral mode's mean
    load halfway between samples, where linear interpolation removes the most variance, is
    above the samples' mean by 0.3-1.2 % (measured 0.82 %; averaged over a step's substeps
    0.64 %, whose static response at midspan, -1.8 mm, is the size of the default study's
    lateral shift); with linearised forces the two are equal to round-off (1e-12)."""
    from bridgesim.studies.realisation import build_run, prepare_inputs

    sc = w_scenario(300.0, "multirate", linearised=linearised)
    run = build_run(prepare_inputs(sc, "W", 0), 1)
    (Wh, Wp, Wa), wt, w = run.wind_shapes, run.wweights, run._wind
    mode = int(np.argmax(np.abs(Wp).max(axis=0)))

    def load(u, ww):
        D, L, M = run.aero.forces(run.U, u, ww, 0 * u, 0 * u, w.alpha_ref, 0 * u)
        return float(Wh[:, mode] @ (wt * L) + Wp[:, mode] @ (wt * D) + Wa[:, mode] @ (wt * M))

    u, ww = run.wind_u, run.wind_w
    at_samples, between = [], []
    for k in range(0, 3000, 3):
        at_samples.append(0.5 * (load(u[:, k], ww[:, k]) + load(u[:, k + 1], ww[:, k + 1])))
        between.append(load(0.5 * (u[:, k] + u[:, k + 1]), 0.5 * (ww[:, k] + ww[:, k + 1])))
    rel = (np.mean(at_samples) - np.mean(between)) / np.mean(between)
    print("relative difference of the mean lateral load", rel)
    if linearised:
        assert abs(rel) <= 1e-12, rel
    else:
        assert -0.012 <= rel <= -0.003, rel


def test_every_mechanism_and_offset_reference_points_stay_close_to_the_substep_scheme(tmp_path):
    """WT over 10 s of Case 3 with every mechanism on (vehicle aerodynamics: the vehicles
    read the wind at their own two points; traffic in the deck's wind: the kept samples'
    increments weighted by each call's occupancy, their derivatives explicit) and with
    drag, lift and moment at three different reference points (the twist rate's
    derivatives and its projection, off by default): h and alpha within 1 % of their RMS,
    p within 2 % of its largest value, the vehicles' largest relative wind within 1e-3. A
    wrong sign, layout or kept sample in any of those paths moves them by far more (the
    deck's part alone is 10-40 % of the response)."""
    import sys

    from bridgesim.config import load_scenario
    from bridgesim.results.tables import read_table
    from bridgesim.studies.realisation import ModalHistory, run_realisation

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from targets import every_mechanism

    out = {}
    for step in ("substep", "multirate"):
        sc = load_scenario(
            ROOT / "scenarios" / "case3.toml",
            {
                "duration_s": 10.0,
                "scenarios": ["WT"],
                "mechanisms": every_mechanism(),
                "aero": {"reference_offsets": [0.05, -0.1, -0.2]},
                "solver": {"run_up_s": 5.0, "deck_aero_step": step, "coupling": "iterated"},
            },
        )
        history = ModalHistory(1)
        res = run_realisation(sc, "WT", 0, tmp_path / step, recorders=[history])
        res.history = history  # (with a results folder the result keeps no history of its own)
        vehicles = read_table(tmp_path / step, "vehicle_summary").sort_values("vehicle_id")
        out[step] = ({c: res.response_at(P.MIDSPAN_X_M, c)[1] for c in ("h", "p", "alpha")}, vehicles)
    (a, va), (b, vb) = out["substep"], out["multirate"]
    for c in ("h", "alpha"):
        assert np.max(np.abs(a[c] - b[c])) <= 0.01 * np.std(a[c]), (c, np.max(np.abs(a[c] - b[c])) / np.std(a[c]))
    assert np.max(np.abs(a["p"] - b["p"])) <= 0.02 * np.max(np.abs(a["p"]))
    wa, wb = va["relative_wind_max"].to_numpy(), vb["relative_wind_max"].to_numpy()
    assert wa.size > 10 and np.allclose(wa, wb, rtol=1e-3)
