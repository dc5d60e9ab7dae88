"""ISO 2631-1 weightings against the standard's table, and the solver's seat filters."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import sosfreqz

from bridgesim.solver import coupling as Cp
from bridgesim.solver import kernel as K
from bridgesim.solver import static_start
from bridgesim.vehicles import comfort as CF
from bridgesim.vehicles.models import build
from bridgesim.vehicles.roughness import generate as generate_road

from conftest import beam_model

#: ISO 2631-1:1997 Table 3 weighting factors (x 1000) at one-third-octave band centres [Hz]
TABLE_WK = {
    1.0: 482,
    1.25: 484,
    1.6: 494,
    2.0: 531,
    2.5: 631,
    3.15: 804,
    4.0: 967,
    5.0: 1039,
    6.3: 1054,
    8.0: 1036,
    10.0: 988,
    12.5: 902,
    16.0: 768,
}
TABLE_WD = {1.0: 1011, 1.25: 1008, 1.6: 968, 2.0: 890, 2.5: 776, 3.15: 642, 4.0: 512, 5.0: 409, 6.3: 323, 8.0: 253}


@pytest.mark.parametrize("name,table", [("Wk", TABLE_WK), ("Wd", TABLE_WD)])
def test_weightings_match_the_standards_table(name, table):
    """The analog weighting to the table's three digits (0.6 %, its rounding at the band
    centres' nominal frequencies), and the solver's digital sections at 0.01 s to 3 % up
    to 12.5 Hz (the bilinear transform's frequency warping, 3 % at 10 Hz)."""
    f = np.array(list(table))
    ref = np.array(list(table.values())) / 1000.0
    np.testing.assert_allclose(CF.weighting_response(f, name), ref, rtol=6e-3)
    low = f <= 12.5
    _, h = sosfreqz(CF.weighting_sos(name, 0.01), worN=f[low], fs=100.0)
    np.testing.assert_allclose(np.abs(h), ref[low], rtol=0.03)


def test_seat_filters_in_the_solver_match_the_weighted_signal():
    """A car crossing a stiff deck on a class B road, one structural step per traffic
    step: the kernel's on-deck sums of the Wk-weighted vertical seat acceleration (squared
    and to the fourth power) equal scipy's filtering of the seat acceleration the pool
    held at every step, to 1e-9 (the same sections; only the summation order differs)."""
    m = build("car")
    dt, speed, length = 0.01, 25.0, 400.0
    deck = beam_model(length, None, 1e4, 3, n_stations=201, f_hz=[40.0, 80.0, 120.0])
    road = generate_road(
        -60.0, length + 60.0, np.random.default_rng(3), "B", y_lines=np.array([-0.775, 0.775]), dx=0.05
    )
    run = Cp.CoupledRun(
        deck, Cp.SolverSettings(aero_mode=Cp.AeroMode.OFF, dt=dt), dt, [m], road, n_ids=1, deck_length=length
    )
    one = np.zeros(1, dtype=int)
    x0 = -40.0
    n = int(round((length - x0) / speed / dt)) - 5
    frames = [
        Cp.Frame(k * dt, one, one, one, one, np.zeros(1), np.array([x0 + speed * k * dt]), np.array([speed]))
        for k in range(n + 1)
    ]
    static_start.initialise(run, frames[0])
    f = run.fleet
    xi, eta = f.seat[0, 0], f.seat[0, 1]
    az, on = [f.ua[0, 0] + xi * f.ua[0, 1] + eta * f.ua[0, 2]], [False]
    for a, b in zip(frames[:-1], frames[1:]):
        run.sync(a, b)
        run.advance()
        az.append(f.ua[0, 0] + xi * f.ua[0, 1] + eta * f.ua[0, 2])
        on.append(bool(f.on_deck[0]))
    wz = CF.weighted(np.array(az[1:]), "Wk", dt)
    sel = np.array(on[1:])
    rec = f.records[0]
    assert sel.sum() > 1000
    assert rec[K.R_AWZ_SQ] == pytest.approx(np.sum(wz[sel] ** 2), rel=1e-9)
    assert rec[K.R_AWZ_4] == pytest.approx(np.sum(wz[sel] ** 4), rel=1e-9)
    aw = np.sqrt(rec[K.R_AWZ_SQ] / sel.sum())
    print(f"car at 90 km/h on class B: aw_z {aw:.3f} m/s^2, VDV {CF.vibration_dose_value(wz[sel], dt):.3f}")
    assert 0.05 < aw < 2.0  # ISO 2631-1 Annex C: 'not uncomfortable' below 0.315, 'very' above 1.25
