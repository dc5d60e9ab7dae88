"""The smoke study's numbers are bit-identical to those of the revision stored in
tests/data/reference_smoke.json (see tests/reference_results.py for how it was written).

A change that moves results on purpose (a new default, a fixed defect) rewrites the file
in the same commit and says in docs/ how the numbers moved and why.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from reference_results import compare, reference_set

REFERENCE = Path(__file__).resolve().parent / "data" / "reference_smoke.json"


@pytest.mark.verify
def test_smoke_results_are_bit_identical_to_the_reference_revision(smoke_study):
    out, _ = smoke_study
    stored = json.loads(REFERENCE.read_text())
    problems = compare(out, stored)
    assert not problems, f"results moved against revision {reference_set(stored)['revision']}:\n" + "\n".join(
        problems[:40]
    )


REFERENCE_ITERATED = Path(__file__).resolve().parent / "data" / "reference_smoke_iterated.json"


@pytest.mark.verify
def test_the_iterated_coupling_reproduces_the_numbers_before_the_staggered_default(tmp_path):
    """With ``solver.coupling = "iterated"`` the smoke study (W, T, WT) is bit-identical
    to the revision in tests/data/reference_smoke_iterated.json: the smoke reference of the
    revisions before the staggered coupling became the default (written at 838c6d5, when
    the multi-rate deck step became the default, and held unchanged up to dfa2d36): the
    scheme is a switch."""
    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    sc = load_scenario(
        Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml",
        overrides={"solver": {"coupling": "iterated"}},
    )
    run_study([sc], ["W", "T", "WT"], [0], tmp_path, progress=False)
    stored = json.loads(REFERENCE_ITERATED.read_text())
    problems = compare(tmp_path, stored)
    assert not problems, f"results moved against revision {reference_set(stored)['revision']}:\n" + "\n".join(
        problems[:40]
    )


REFERENCE_SUBSTEP = Path(__file__).resolve().parent / "data" / "reference_smoke_substep.json"


@pytest.mark.verify
def test_the_substep_deck_step_reproduces_the_numbers_before_the_multirate_default(tmp_path):
    """With ``solver.deck_aero_step = "substep"`` the smoke study (W, T, WT) is
    bit-identical to the revision in tests/data/reference_smoke_substep.json: the smoke
    reference of the revisions before the multi-rate deck step became the default (written
    at 63b847c, its znver5 set at 6bc3e88): the scheme is a switch."""
    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    sc = load_scenario(
        Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml",
        overrides={"solver": {"deck_aero_step": "substep", "coupling": "iterated"}},
    )
    run_study([sc], ["W", "T", "WT"], [0], tmp_path, progress=False)
    stored = json.loads(REFERENCE_SUBSTEP.read_text())
    problems = compare(tmp_path, stored)
    assert not problems, f"results moved against revision {reference_set(stored)['revision']}:\n" + "\n".join(
        problems[:40]
    )


REFERENCE_DEFLECTION_THEORY = Path(__file__).resolve().parent / "data" / "reference_smoke_deflection_theory.json"


@pytest.mark.verify
def test_the_deflection_theory_bridge_reproduces_the_numbers_before_the_cable_model(tmp_path):
    """With ``bridge.structure = "deflection_theory"`` the smoke study (W, T, WT) is
    bit-identical to the revision in tests/data/reference_smoke_deflection_theory.json (the
    smoke reference of the revisions before the cable model, bridgesim.bridge.suspension): the new
    structure is a switch."""
    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    sc = load_scenario(
        Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml",
        overrides={
            "bridge": {"structure": "deflection_theory"},
            "solver": {"deck_aero_step": "substep", "coupling": "iterated"},
        },
    )
    run_study([sc], ["W", "T", "WT"], [0], tmp_path, progress=False)
    stored = json.loads(REFERENCE_DEFLECTION_THEORY.read_text())
    problems = compare(tmp_path, stored)
    assert not problems, f"results moved against revision {reference_set(stored)['revision']}:\n" + "\n".join(
        problems[:40]
    )


REFERENCE_BILATERAL = Path(__file__).resolve().parent / "data" / "reference_smoke_bilateral.json"


@pytest.mark.verify
def test_bilateral_contact_and_the_previous_empty_truck_reproduce_earlier_numbers(tmp_path):
    """With ``mechanisms.unilateral_tyre_contact = false`` and the unloaded truck of earlier
    releases (parameters.TRUCK_UNLOADED_BEFORE_AIR_SPRINGS as an override), the smoke
    study's T and WT runs are bit-identical to those of the revision in
    tests/data/reference_smoke_bilateral.json: written at d3a96d0, before unilateral contact
    and the empty semitrailer's own suspension existed, and re-recorded at b8f4a90 when the
    mode signs were fixed by the shapes (its "history"): both mechanisms are switches (the
    bridge the deflection-theory model of those revisions)."""
    from bridgesim import parameters as P
    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    sc = load_scenario(
        Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml",
        overrides={
            "mechanisms": {"unilateral_tyre_contact": False},
            "vehicles": {"overrides": {"truck_unloaded": P.TRUCK_UNLOADED_BEFORE_AIR_SPRINGS}},
            "solver": {"start": "static", "deck_aero_step": "substep", "coupling": "iterated"},
            "turbulence": {"n_points": 135},
            "bridge": {"structure": "deflection_theory"},
        },
    )
    run_study([sc], ["T", "WT"], [0], tmp_path, progress=False)
    stored = json.loads(REFERENCE_BILATERAL.read_text())
    problems = compare(tmp_path, stored, scenarios=("T", "WT"))
    assert not problems, f"results moved against revision {reference_set(stored)['revision']}:\n" + "\n".join(
        problems[:40]
    )


REFERENCE_STATIC_START = Path(__file__).resolve().parent / "data" / "reference_smoke_static_start.json"


@pytest.mark.verify
def test_the_static_start_reproduces_the_numbers_before_the_stationary_start(tmp_path):
    """With ``solver.start = "static"`` and the earlier wind grid (``turbulence.n_points =
    135``) the smoke study (W, T, WT) is bit-identical to the revision in
    tests/data/reference_smoke_static_start.json: written at 4dd441d, before the stationary
    start and the converged wind grid, and re-recorded at b8f4a90 when the mode signs were
    fixed by the shapes (its "history"): the new start is a switch, the grid a setting
    (and the bridge the deflection-theory model of those revisions)."""
    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    sc = load_scenario(
        Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml",
        overrides={
            "solver": {"start": "static", "deck_aero_step": "substep", "coupling": "iterated"},
            "turbulence": {"n_points": 135},
            "bridge": {"structure": "deflection_theory"},
        },
    )
    run_study([sc], ["W", "T", "WT"], [0], tmp_path, progress=False)
    stored = json.loads(REFERENCE_STATIC_START.read_text())
    problems = compare(tmp_path, stored)
    assert not problems, f"results moved against revision {reference_set(stored)['revision']}:\n" + "\n".join(
        problems[:40]
    )
