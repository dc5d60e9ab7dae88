"""The WT against W+T attribution (bridgesim.studies.attribution): its steps, its arithmetic, and an
end-to-end run on a short smoke study."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bridgesim.config import Scenario
from bridgesim.studies import attribution as A

SMOKE = Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml"
P_MID = 1347.0  # midspan [m]


def test_steps_switch_one_mechanism_on_at_a_time_and_rerun_only_what_it_changes():
    steps = A.steps()
    assert [s.mechanism for s in steps] == ["none", *A.MECHANISMS]
    assert [s.on for s in steps] == [A.MECHANISMS[:k] for k in range(5)]
    assert steps[0].runs == ("W", "T", "WT")
    assert steps[1].runs == ("T", "WT") and steps[1].w_folder == steps[0].folder  # W has no vehicles
    assert steps[2].runs == ("W", "WT") and steps[2].t_folder == steps[1].folder  # T has no wind
    assert steps[3].runs == ("T", "WT")  # a moving vehicle's lift in still air is T's
    assert steps[4].runs == ("WT",)
    assert steps[4].w_folder == steps[2].folder and steps[4].t_folder == steps[3].folder


def test_variant_sets_every_switch_of_the_attribution():
    none = A.variant(Scenario(), [])
    assert not any(getattr(none.mechanisms, m) for m in A.MECHANISMS)
    every = A.variant(Scenario(), A.MECHANISMS)
    assert all(getattr(every.mechanisms, m) for m in A.MECHANISMS)
    assert every.mechanisms.unilateral_tyre_contact == Scenario().mechanisms.unilateral_tyre_contact  # not its switch
    with pytest.raises(ValueError, match="unknown mechanisms"):
        A.variant(Scenario(), ["wishful_thinking"])


def test_the_older_keys_of_a_switch_are_read_as_the_mechanism():
    s = Scenario.model_validate({"solver": {"vehicle_model": "moving_force"}})
    assert s.mechanisms.vehicle_bridge_interaction is False
    assert "vehicle_model" not in s.model_dump()["solver"]  # one switch is kept, the mechanism
    s = Scenario.model_validate({"aero": {"linearised": True}, "mechanisms": {"nonlinear_deck_forces": False}})
    assert s.mechanisms.nonlinear_deck_forces is False and "linearised" not in s.model_dump()["aero"]
    with pytest.raises(ValueError, match="disagree"):
        Scenario.model_validate({"aero": {"linearised": True}, "mechanisms": {"nonlinear_deck_forces": True}})
    with pytest.raises(ValueError, match="allowed 'dynamic' or 'moving_force'"):
        Scenario.model_validate({"solver": {"vehicle_model": "sticky"}})


def test_contributions_are_paired_differences_that_add_up_to_the_last_step():
    """A made-up table of differences per step and realisation: the added parts are the
    paired step-to-step differences, their mean and standard error by hand, and they sum to
    the last step's difference; a realisation missing at one step is left out everywhere."""
    rng = np.random.default_rng(2)
    rows = []
    diffs = rng.normal(0.0, 1.0, (6, 5)).cumsum(axis=1)
    for r in range(6):
        for k in range(5):
            if r == 5 and k == 3:
                continue  # realisation 5 lacks step 3
            rows.append((k, "", 3, r, "midspan", "h", "max", 10.0 + diffs[r, k], 10.0, diffs[r, k]))
    per_realisation = pd.DataFrame(rows, columns=A._DIFFERENCE_COLUMNS)
    table = A.attribution_table(None, per_realisation=per_realisation)
    assert (table["n"] == 5).all()
    gap = A.attribution_table(None, per_realisation=per_realisation[per_realisation["step"] != 2])
    assert np.isnan(gap.set_index("step").loc[3, "added"])  # a missing step is not folded into the next
    d = diffs[:5]
    added = np.diff(d, axis=1, prepend=0.0)
    np.testing.assert_allclose(table["added"], added.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(table["added_se"], added.std(axis=0, ddof=1) / np.sqrt(5), rtol=1e-12)
    assert table["added"].sum() == pytest.approx(table["difference"].iloc[-1], rel=1e-12)


def test_co_coherence_of_a_delayed_copy_and_of_independent_records():
    """A record against itself: 1; against an independent one: ~0 (|mean| < 0.05 over the
    band: the estimate's scatter with 31 segments x 50 pairs is ~0.02); against a copy
    delayed by tau: cos(2 pi f tau), the co-coherence of a frozen travelling wave (within
    0.05 where the windowed estimate's bias is small, f tau < 0.25)."""
    rng = np.random.default_rng(8)
    a = rng.standard_normal((50, 16384))
    f, c = A.co_coherence(a, a, 0.1)
    np.testing.assert_allclose(c, 1.0, rtol=1e-12)
    _, c0 = A.co_coherence(a, rng.standard_normal(a.shape), 0.1)
    assert abs(c0[1:].mean()) < 0.05
    delay = 5  # samples: tau = 0.5 s
    _, cd = A.co_coherence(a[:, delay:], a[:, :-delay], 0.1)
    band = (f > 0) & (f * 0.5 < 0.25)
    np.testing.assert_allclose(cd[band], np.cos(2 * np.pi * f[band] * 0.5), atol=0.05)


def test_attribute_command_on_a_tiny_study(tmp_path, capsys):
    """`bridgesim attribute` on 1 s of the full model (tests/data/tiny.toml, make test's
    horizon): every step's folder, each mechanism once per location and quantity, the
    contributions adding up to the last step's difference, the CSV the table, and
    ``--analyse-only`` reading the folder again. The physics of a longer record is in
    test_attribution_of_a_short_smoke_study (make verify)."""
    from bridgesim.cli import main

    from conftest import TINY

    out, csv = tmp_path / "attribution", tmp_path / "attribution.csv"
    args = ["attribute", str(TINY), "--duration", "1", "--out", str(out), "--quiet", "--location", "all"]
    assert main([*args, "--csv", str(csv)]) == 0
    assert "traffic_deck_aerodynamics" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(s.folder for s in A.steps())
    table = A.attribution_table(out)
    assert set(table["mechanism"]) == {"none", *A.MECHANISMS} and set(table["location"]) == {"midspan", "span"}
    for _, part in table.groupby(["case", "location", "quantity"]):
        assert len(part) == len(A.steps())
        assert part["added"].sum() == pytest.approx(part["difference"].iloc[-1], rel=1e-9, abs=1e-15)
    assert len(pd.read_csv(csv)) >= len(table)
    assert main(["attribute", "--analyse-only", "--out", str(out), "--format", "json"]) == 0
    assert capsys.readouterr().out.lstrip().startswith(("[", "{"))


@pytest.mark.verify
def test_attribution_of_a_short_smoke_study(smoke_attribution):
    """Every step of a 10 s smoke study: the table has each mechanism once per quantity, the
    contributions add up to the last step's difference, and the crosswind on the vehicles
    pushes the deck downwind (its side forces act along +y): it adds to p at midspan. The
    steps' shared traffic recordings are gone once every step is done."""
    assert not (smoke_attribution / A.FRAMES_FOLDER).exists()
    table = A.attribution_table(smoke_attribution)
    assert set(table["mechanism"]) == {"none", *A.MECHANISMS}
    for _, part in table.groupby(["case", "location", "quantity"]):
        assert part["added"].sum() == pytest.approx(part["difference"].iloc[-1], rel=1e-9, abs=1e-15)
    mid = table[(table["location"] == "midspan") & (table["mechanism"] == "vehicle_aerodynamics")].set_index("quantity")
    assert mid.loc["p_max", "added"] > 0 and mid.loc["p_min", "added"] > 0


# ---------------------------------------------------------------------------------------
# each mechanism alone: the sign and size its physics predicts
# ---------------------------------------------------------------------------------------
def _free_vertical_period(model, vehicle_model, xs, lane_y, j, t_end=240.0):
    """Free vibration of mode j with parked vehicles (no wind, flat road): the period of
    q_j from its upward zero crossings (linear interpolation) after the first two cycles."""
    from bridgesim import parameters as P
    from bridgesim.solver import coupling as Cp
    from bridgesim.solver import static_start
    from bridgesim.vehicles.models import build
    from bridgesim.vehicles.roughness import RoadSurface

    fleet = [build(name) for name in P.VEHICLE_CLASSES]
    n = len(xs)
    truck = P.VEHICLE_CLASSES.index("truck_loaded")
    frame = Cp.Frame(
        0.0, np.arange(n), np.full(n, truck), np.zeros(n, int), np.zeros(n, int), np.full(n, lane_y), xs, np.zeros(n)
    )
    settings = Cp.SolverSettings(aero_mode=Cp.AeroMode.OFF, moving_force=vehicle_model == "moving_force")
    run = Cp.CoupledRun(model, settings, 0.1, fleet, RoadSurface.flat(-200, 3000), n_ids=n)
    q_static = static_start.initialise(run, frame).copy()
    run.qd[j] = 5.0  # a kick in mode j [sqrt(kg) m/s]: ~0.01 m at midspan
    t, q = [0.0], [0.0]
    for k in range(int(t_end / 0.1)):
        run.sync(frame, frame)
        run.advance()
        t.append(0.1 * (k + 1))
        q.append(run.q[j] - q_static[j])
    t, q = np.array(t), np.array(q)
    up = np.flatnonzero((q[:-1] < 0) & (q[1:] >= 0))
    crossings = t[up] - q[up] * (t[up + 1] - t[up]) / (q[up + 1] - q[up])
    return np.diff(crossings[2:]).mean(), fleet[truck]


def test_vehicle_mass_lowers_the_first_vertical_frequency_by_the_added_mass_ratio():
    """Vehicle-bridge interaction alone: 20 loaded trucks parked about midspan lower the first
    symmetric vertical mode's frequency. Predicted: f/f0 = 1/sqrt(1 + sum_v m_v h_j(x_v)^2)
    (modal mass 1; the trucks' suspensions, 1-2 Hz, move with a 0.1 Hz deck as rigid
    masses), checked against the frequency of the free vibration the coupled solver gives
    (within 1 %: the other modes the masses couple in and the suspensions' own dynamics);
    as moving forces (the mechanism off) the frequency is the bare one (within 0.2 %: the
    period read from 20-odd zero crossings)."""
    from bridgesim.bridge.structure import build

    model = build(n_modes=12)
    j = next(i for i, (k, s) in enumerate(zip(model.kind, model.symmetry)) if k == "vertical" and s == "symmetric")
    xs = np.linspace(P_MID - 200.0, P_MID + 200.0, 20)
    period_force, truck = _free_vertical_period(model, "moving_force", xs, -5.0, j)
    period_dyn, _ = _free_vertical_period(model, "dynamic", xs, -5.0, j)
    f0 = model.f_hz[j]
    assert 1.0 / period_force == pytest.approx(f0, rel=0.002)
    h, _, _ = model.shapes(xs)
    predicted = 1.0 / np.sqrt(1.0 + truck.mass_kg * np.sum(h[:, j] ** 2))
    assert predicted < 0.99  # the check has something to see
    assert (1.0 / period_dyn) / f0 == pytest.approx(predicted, rel=0.01)
