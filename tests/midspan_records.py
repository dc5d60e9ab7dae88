"""The time domain's midspan records against the frequency domain's spectra: what the
quasi-steady (tests/test_buffeting.py) and the unsteady (tests/test_unsteady.py)
comparisons share.

The standard error of an RMS from a record of finite length is derived from the
frequency-domain spectrum itself (BuffetingResult.rms_relative_error; Bendat & Piersol
sec. 8.2), pooled over the records.
"""

from __future__ import annotations

import numpy as np

from bridgesim import parameters as P

COMPONENTS = ("h", "p", "alpha")


def midspan_records(scenario, realisations: int) -> list[dict]:
    """The W runs' midspan histories of h, p and alpha, realisation by realisation."""
    from bridgesim.studies.realisation import run_realisation

    records = []
    for r in range(realisations):
        res = run_realisation(scenario, "W", r)
        records.append({c: res.response_at(P.MIDSPAN_X_M, c)[1] for c in COMPONENTS})
    return records


def rms_misses(fd, records, record_s: float, label: str, allowance: float = 0.0) -> list:
    """The components whose pooled RMS of ``records`` at midspan lies further than 3
    standard errors (plus ``allowance``, a fraction) from the frequency domain's ``fd``,
    as (component, ratio, standard error); each ratio and error printed."""
    misses = []
    for c in COMPONENTS:
        td = np.sqrt(np.mean([np.var(rec[c]) for rec in records]))
        se = float(fd.rms_relative_error(c, record_s)[0]) / np.sqrt(len(records))
        ratio = td / fd.rms[c][0]
        print(f"{label} {c}: time / frequency domain RMS {ratio:.3f}, standard error {se:.3f}")
        if not abs(ratio - 1.0) <= 3.0 * se + allowance:
            misses.append((c, ratio, se))
    return misses
