"""WT against W+T, mechanism by mechanism: which effect makes the combined response differ.

The study's question is whether the bridge under wind and traffic together (WT) responds as
the sum of the separate analyses (W+T, the time-synchronous sum of the W and T histories of
the same seed). This module switches the mechanisms that can make them differ on one at a
time, in a stated order, with the same seeds, and splits WT - (W+T) into what each adds.

Mechanisms (scenario keys under ``[mechanisms]``), in the order they are switched on:

1. ``vehicle_bridge_interaction``: the vehicles' mass, suspension and tyres on the deck and
   the road under them (off: their static axle loads as moving forces);
2. ``nonlinear_deck_forces``: the full quasi-steady deck forces (off: linearised);
3. ``vehicle_aerodynamics``: crosswind on the vehicles, into the deck through the tyres;
4. ``traffic_deck_aerodynamics``: the deck's coefficients change with the vehicles on it.

Step 0 has all four off. What is left there is linear: the motion-dependent (aerodynamic
damping and stiffness) forces of the mean wind act on the traffic's response in WT, while
T is run without wind, so WT_0 - (W_0 + T_0) is the wind's damping of the traffic response
(zero when T runs with those forces: the linearity invariant of tests/test_coupling.py).
Step k has mechanisms 1..k on; the contribution of mechanism k is D_k - D_(k-1), with
D_k = metric(WT_k) - metric(W_k + T_k), paired by realisation (same wind, traffic, road).
The W runs depend only on mechanism 2 (W has no vehicles); the T runs on mechanisms 1 and 3
(T has no wind, but a moving vehicle meets a relative wind of its own speed, and its lift in
still air is part of T once the vehicles' aerodynamics is on); so a step reruns only what
its mechanism changes, and step 3's share is the crosswind's, not the vehicles' own
headwind's.

Metrics at each deck point: the largest and the smallest value of h, p and alpha over the
record, and the RMS of their fluctuation about the record mean; "midspan" is their value
there, "span" the largest maximum, smallest minimum and largest RMS anywhere on the deck.
Across realisations: mean, standard error of the mean (sample SD / sqrt(n)) and t = mean /
SE (significant at 5 % when |t| exceeds Student's two-sided critical value for n - 1
degrees of freedom: 2.57 for n = 6).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .. import mechanisms
from .. import parameters as P
from ..config import Scenario
from ..results.tables import deck_grid, read_table
from .recorders import Recorder

#: the mechanisms in the order they are switched on (their table: bridgesim.mechanisms)
MECHANISMS = mechanisms.attribution_order()
#: the mechanisms a W run depends on (it has no vehicles), and those a T run depends on (it
#: has no wind, but the vehicles' own motion makes a relative wind: their lift in still air)
W_DEPENDS_ON = tuple(m for m in mechanisms.changes("W") if m in MECHANISMS)
T_DEPENDS_ON = tuple(m for m in mechanisms.changes("T") if m in MECHANISMS)
#: the recorded traffic frames the steps share, in the attribution folder while it runs
FRAMES_FOLDER = ".frames"
COMPONENTS = ("h", "p", "alpha")
METRICS = ("max", "min", "rms")
LOCATIONS = ("midspan", "span")


@dataclass(frozen=True)
class Step:
    """One step of the attribution: mechanisms 1..index on.

    Attributes
    ----------
    index : int
        0 (all off) .. len(MECHANISMS).
    folder : str
        Its results folder's name under the attribution folder.
    w_folder, t_folder : str
        The folders holding the W and T runs it pairs with (its own or an earlier step's).
    runs : tuple of str
        The scenarios this step runs itself.
    """

    index: int
    folder: str
    w_folder: str
    t_folder: str
    runs: tuple

    @property
    def mechanism(self) -> str:
        """The mechanism this step switches on ("none" for step 0)."""
        return "none" if self.index == 0 else MECHANISMS[self.index - 1]

    @property
    def on(self) -> tuple:
        return MECHANISMS[: self.index]


def steps() -> list[Step]:
    """The steps in order, with the folders each reads its W and T runs from."""
    out = []
    w_folder = t_folder = None
    for k in range(len(MECHANISMS) + 1):
        name = f"{k}-{'none' if k == 0 else MECHANISMS[k - 1]}"
        runs = ["WT"]
        if k == 0 or MECHANISMS[k - 1] in W_DEPENDS_ON:
            w_folder = name
            runs.insert(0, "W")
        if k == 0 or MECHANISMS[k - 1] in T_DEPENDS_ON:
            t_folder = name
            runs.insert(-1, "T")
        out.append(Step(k, name, w_folder, t_folder, tuple(runs)))
    return out


def variant(scenario: Scenario, on) -> Scenario:
    """``scenario`` with exactly the mechanisms ``on`` switched on (the others of the
    attribution off).

    Examples
    --------
    >>> from bridgesim.config import Scenario
    >>> v = variant(Scenario(), ["nonlinear_deck_forces"])
    >>> v.mechanisms.vehicle_bridge_interaction, v.mechanisms.nonlinear_deck_forces, v.mechanisms.vehicle_aerodynamics
    (False, True, False)
    """
    on = set(on)
    unknown = on - set(MECHANISMS)
    if unknown:
        raise ValueError(f"unknown mechanisms {sorted(unknown)}; known: {', '.join(MECHANISMS)}")
    data = scenario.model_dump(mode="json")
    for m in MECHANISMS:
        data["mechanisms"][m] = m in on
    return Scenario.model_validate(data)


def carried(scenario: Scenario, on) -> bool:
    """Whether ``scenario``'s deck model carries every mechanism of ``on``: the unsteady
    model does not carry those of bridgesim.mechanisms.QUASI_STEADY_ONLY, so an attribution
    on it stops before their step."""
    return scenario.aero.model == "quasi-steady" or not set(on) & set(mechanisms.QUASI_STEADY_ONLY)


def run_attribution(
    scenarios: list[Scenario],
    out_dir,
    realisations=None,
    workers: int = 1,
    progress: bool = True,
    share_traffic: bool = True,
    **study_kw,
) -> dict:
    """Run every step's scenarios (complete runs are skipped: the study's resume).

    Parameters
    ----------
    scenarios : list of Scenario
        One per case (e.g. the three case files); their own mechanism switches are replaced.
        With the unsteady deck model (``aero.model``) every step runs on it, and the steps
        of mechanisms it does not carry are left out (:func:`carried`).
    out_dir : path-like
        The attribution folder; step k's results go to ``out_dir/<k>-<mechanism>``.
    realisations : sequence of int, optional
        Default: each scenario's own count.
    workers : int
        Processes (bridgesim.studies.study.run_study).
    share_traffic : bool
        One SUMO run per realisation and case for every step (default): the first step
        that runs a realisation's traffic records its frames in ``out_dir/.frames``, the
        other steps replay them (the same numbers; the recordings are removed when every
        step is done). False: every T and WT run steps SUMO itself.
    **study_kw
        Passed to :func:`bridgesim.studies.study.run_study` (e.g. ``scheduler``).

    Returns
    -------
    dict
        Step folder name -> its StudyResults.
    """
    import shutil

    from ..results.layout import ResultsFolderError
    from ..results.storage import is_url
    from .study import run_study

    out = Path(out_dir)
    # the steps switch mechanisms SUMO does not read: a realisation's traffic is recorded
    # by the first step that runs it and replayed by the others (kept until the last step
    # is done, so an attribution resumed after a stop still replays it)
    frames_dir = None if is_url(out_dir) or not share_traffic else out / FRAMES_FOLDER
    done = {}
    left_out = [step for step in steps() if not all(carried(s, step.on) for s in scenarios)]
    for step in left_out:  # a step of another deck model would be read into the table
        if (out / step.folder / "table=runs").exists():
            raise ResultsFolderError(
                f"{out / step.folder}: runs of step {step.index} ({step.mechanism}), which the unsteady deck model "
                "leaves out; give the attribution on it a folder of its own (--out)"
            )
    for step in steps():
        if step in left_out:
            continue  # a mechanism the deck model does not carry: the step is left out
        variants = [variant(s, step.on) for s in scenarios]
        done[step.folder] = run_study(
            variants,
            list(step.runs),
            realisations,
            out / step.folder,
            workers=workers,
            progress=progress,
            frames_dir=frames_dir,
            share_traffic=share_traffic,
            **study_kw,
        )
    if frames_dir is not None:
        shutil.rmtree(frames_dir, ignore_errors=True)
    return done


def _response(out_dir, case: int, scenario: str, realisation: int, x: np.ndarray):
    """(t, h, p, alpha) histories at ``x`` of one run, from its modal table and model."""
    from ..analysis.envelopes import load_model, modal_coordinates, modal_histories

    runs = read_table(out_dir, "runs", case=case, scenario=scenario, realisation=realisation)
    if runs.empty:
        raise FileNotFoundError(f"{out_dir}: no {scenario} run of case {case}, realisation {realisation}")
    model = load_model(out_dir, runs.iloc[0])
    df = modal_histories(out_dir, case, scenario, realisation)
    q = modal_coordinates(df)
    return df["t"].to_numpy(), [q @ phi.T for phi in model.shapes(x)]


def _metrics(fields) -> dict:
    """Per component: (max, min, rms about the mean) along x, each an array over x."""
    out = {}
    for comp, f in zip(COMPONENTS, fields):
        out[(comp, "max")] = f.max(axis=0)
        out[(comp, "min")] = f.min(axis=0)
        out[(comp, "rms")] = f.std(axis=0)
    return out


def _located(metrics: dict, i_mid: int) -> dict:
    """(location, component, metric) -> value: at midspan, and the span's extreme."""
    out = {}
    for (comp, metric), v in metrics.items():
        out[("midspan", comp, metric)] = float(v[i_mid])
        out[("span", comp, metric)] = float(v.min() if metric == "min" else v.max())
    return out


_DIFFERENCE_COLUMNS = [
    "step",
    "mechanism",
    "case",
    "realisation",
    "location",
    "component",
    "metric",
    "wt",
    "superposition",
    "difference",
]


def realisation_differences(out_dir, x=None) -> pd.DataFrame:
    """WT and W+T metrics of every step, case and realisation found in ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        An attribution folder (:func:`run_attribution`).
    x : array_like, optional
        Deck points [m]; default the envelope grid (10 m, midspan exactly).

    Returns
    -------
    pandas.DataFrame
        One row per (step, case, realisation, location, component, metric): ``wt``,
        ``superposition`` (W+T) and ``difference`` (their difference) in m or rad.
    """
    out = Path(out_dir)
    x = np.asarray(deck_grid(P.ENVELOPE_SPACING_M) if x is None else x, dtype=float)
    i_mid = int(np.argmin(np.abs(x - P.MIDSPAN_X_M)))
    read = {}  # a W or T run serves several steps: read it once

    def response(folder, case, scenario, realisation):
        key = (str(folder), case, scenario, realisation)
        if key not in read:
            read[key] = _response(folder, case, scenario, realisation, x)
        return read[key]

    rows = []
    for step in steps():
        folder = out / step.folder
        if not (folder / "table=runs").exists():
            continue
        wt_runs = read_table(folder, "runs", scenario="WT")
        for case, realisation in wt_runs[["case", "realisation"]].drop_duplicates().itertuples(index=False):
            case, realisation = int(case), int(realisation)
            try:
                t_wt, wt = _response(folder, case, "WT", realisation, x)
                t_w, w = response(out / step.w_folder, case, "W", realisation)
                t_t, tr = response(out / step.t_folder, case, "T", realisation)
            except FileNotFoundError:
                continue  # a step not run to the end: left out, not guessed
            if not (np.array_equal(t_wt, t_w) and np.array_equal(t_w, t_t)):
                raise ValueError(f"{folder}: case {case} realisation {realisation}: W, T and WT time grids differ")
            a = _located(_metrics(wt), i_mid)
            b = _located(_metrics([fw + ft for fw, ft in zip(w, tr)]), i_mid)
            for key in a:
                rows.append((step.index, step.mechanism, case, realisation, *key, a[key], b[key], a[key] - b[key]))
    return pd.DataFrame(rows, columns=_DIFFERENCE_COLUMNS)


def _mean_se(values: np.ndarray) -> tuple[float, float]:
    n = values.size
    return float(values.mean()), float(values.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")


def attribution_table(out_dir, x=None, per_realisation: pd.DataFrame | None = None) -> pd.DataFrame:
    """The attribution: per case, location, component and metric, WT - (W+T) at each step
    and what each mechanism adds, paired by realisation.

    Only realisations present at every step count (so the contributions add up to the last
    step's difference exactly).

    Returns
    -------
    pandas.DataFrame
        ``case``, ``location``, ``quantity`` (e.g. ``h_max``), ``step``, ``mechanism``,
        ``n``, ``superposition`` (mean W+T metric), ``difference`` and ``difference_se``
        (WT - (W+T) at this step), ``added`` and ``added_se`` (this step's difference minus
        the previous step's; step 0: its difference), ``t`` (added / added_se), ``added_rel``
        and ``added_rel_se`` (added and its SE over the last step's mean |W+T|).
    """
    d = realisation_differences(out_dir, x) if per_realisation is None else per_realisation
    if d.empty:
        raise FileNotFoundError(f"{out_dir}: no complete attribution step (W, T and WT of a realisation)")
    keys = ["case", "location", "component", "metric"]
    rows = []
    for key, part in d.groupby(keys, sort=False):
        wide = part.pivot_table(index="realisation", columns="step", values="difference")
        sup = part.pivot_table(index="realisation", columns="step", values="superposition")
        complete = wide.dropna().index
        wide, sup = wide.loc[complete], sup.loc[complete]
        if wide.empty:
            continue
        scale = float(np.abs(sup.iloc[:, -1]).mean()) or np.nan
        for k in wide.columns:
            diff = wide[k].to_numpy()
            if k == 0:
                added = diff
            elif k - 1 in wide.columns:
                added = diff - wide[k - 1].to_numpy()
            else:  # the step before is missing: what this one adds is not known
                added = np.full_like(diff, np.nan)
            dm, ds = _mean_se(diff)
            am, ase = _mean_se(added)
            rows.append(
                {
                    "case": int(key[0]),
                    "location": key[1],
                    "quantity": f"{key[2]}_{key[3]}",
                    "step": int(k),
                    "mechanism": "none" if k == 0 else MECHANISMS[k - 1],
                    "n": int(diff.size),
                    "superposition": float(sup[k].mean()),
                    "difference": dm,
                    "difference_se": ds,
                    "added": am,
                    "added_se": ase,
                    "t": am / ase if ase and np.isfinite(ase) and ase > 0 else np.nan,
                    "added_rel": am / scale,
                    "added_rel_se": ase / scale,
                }
            )
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------
# the correlation claim: spanwise co-coherence of the deck's aerodynamic forces
# ---------------------------------------------------------------------------------------
class _DeckForceRecorder(Recorder):
    """The deck's aerodynamic forces per unit length at the wind points after every
    recorded traffic step (the last structural substep's converged pass) [N/m, N/m, N m/m]."""

    def __init__(self):
        self.rows = []

    def start(self, run, n_steps):
        if run.settings.deck_aero_step != "substep":
            raise ValueError("the deck's forces at the wind points are formed by the substep scheme only")
        self.weights = np.where(run.wweights > 0, run.wweights, 1.0)
        self.x = run.wind_x

    def step(self, run, info):
        if info.k_rec is not None and info.k > 0:  # forces exist once a step has been taken
            sc = run._scratch
            self.rows.append(np.stack([sc.D, sc.L, sc.M]) / self.weights)


def co_coherence(a: np.ndarray, b: np.ndarray, dt: float, nperseg: int = 1024):
    """Co-coherence Re S_ab / sqrt(S_aa S_bb) of two records against frequency (Welch).

    Parameters
    ----------
    a, b : ndarray
        (..., samples) records on the same time grid (leading axes: pairs).
    dt : float
        Sample interval [s].
    nperseg : int
        Welch segment length [samples] (Hann window, half overlap).

    Returns
    -------
    (f, coco) : ndarray, ndarray
        Frequencies [Hz] and the co-coherence [-] (pairs averaged in the cross- and
        auto-spectra first).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(8192)
    >>> f, c = co_coherence(x, x, 0.1)
    >>> bool(np.allclose(c, 1.0))
    True
    """
    from scipy.signal import csd, welch

    n = min(nperseg, a.shape[-1])
    f, s_ab = csd(a, b, fs=1.0 / dt, nperseg=n, axis=-1)
    _, s_aa = welch(a, fs=1.0 / dt, nperseg=n, axis=-1)
    _, s_bb = welch(b, fs=1.0 / dt, nperseg=n, axis=-1)
    lead = tuple(range(s_ab.ndim - 1))
    s_ab, s_aa, s_bb = (s.mean(axis=lead) if lead else s for s in (s_ab, s_aa, s_bb))
    with np.errstate(invalid="ignore", divide="ignore"):
        return f, np.real(s_ab) / np.sqrt(s_aa * s_bb)


def force_coherence(
    scenario: Scenario,
    realisation: int = 0,
    separations_m=(5.0, 10.0, 20.0, 40.0, 80.0),
    band_hz=(0.05, 0.5),
    scales=(0.0, 1.0),
):
    """Spanwise co-coherence of the deck's aerodynamic forces in WT, with the traffic in the
    deck's wind scaled by each of ``scales`` (0: the bare deck), same seed.

    The crosswind on the vehicles is switched off in these runs, so the forces recorded are
    the deck's own (the vehicles' side forces would otherwise be lumped in), and the deck's
    forces are stepped by the substep scheme (``solver.deck_aero_step = "substep"``), which
    forms them at every wind point (the multi-rate step forms their modal loads). Pairs of wind
    points ``separation`` apart over the main span; the co-coherence is averaged over the
    pairs' spectra and then over ``band_hz`` (where the deck's leading modes and most of the
    turbulence energy lie).

    Returns
    -------
    pandas.DataFrame
        ``scale``, ``force`` (drag, lift, moment), ``separation_m``, ``co_coherence``.
    """
    from .realisation import run_realisation

    if scenario.aero.model != "quasi-steady":
        raise ValueError("the deck's forces' co-coherence is measured on the quasi-steady forces (aero.model)")
    rows = []
    lo, hi = P.SPANS_M[0], P.SPANS_M[0] + P.SPANS_M[1]
    for scale in scales:
        mech = scenario.mechanisms.model_copy(
            update={
                "vehicle_aerodynamics": False,
                "traffic_deck_aerodynamics": scale > 0,
                "traffic_deck_aero_scale": float(scale) if scale > 0 else 1.0,
            }
        )
        # the forces at every wind point of a converged pass exist in the substep scheme; the
        # multi-rate step forms the still deck's loads on the modes (docs/multirate.md); and
        # a converged pass is the iterated coupling's (docs/staggered.md)
        solver = scenario.solver.model_copy(update={"deck_aero_step": "substep", "coupling": "iterated"})
        rec = _DeckForceRecorder()
        run_realisation(
            scenario.model_copy(update={"mechanisms": mech, "solver": solver}), "WT", realisation, recorders=[rec]
        )
        forces = np.array(rec.rows)  # (samples, 3, points)
        x = rec.x
        dx = float(np.median(np.diff(x)))
        inside = np.flatnonzero((x >= lo) & (x <= hi))
        by_point = [forces[:, c, :].T for c in range(3)]  # (points, samples) per force
        for sep in separations_m:
            m = max(int(round(sep / dx)), 1)
            i = inside[inside + m <= inside[-1]]
            for name, rec_c in zip(("drag", "lift", "moment"), by_point):
                f, coco = co_coherence(rec_c[i], rec_c[i + m], scenario.traffic.dt_s)
                band = (f >= band_hz[0]) & (f <= band_hz[1])
                rows.append(
                    {"scale": scale, "force": name, "separation_m": m * dx, "co_coherence": float(coco[band].mean())}
                )
    return pd.DataFrame(rows)
