"""The physical mechanisms that can be switched off, declared once.

Each row of :data:`MECHANISMS` is one mechanism: its scenario key under ``[mechanisms]``,
its default, the solver setting it drives (the kernel's flag), where it stands in the
attribution of WT - (W+T) (bridgesim.studies.attribution) and which of the W and T runs it
changes, and what it is. From the table come

- the scenario's ``[mechanisms]`` section (:func:`config_fields`, read by
  :class:`bridgesim.config.MechanismsConfig`);
- the solver's flags (:func:`solver_flags`, read by ``inputs.solver_settings``);
- the attribution's order and which runs each step reruns (:func:`attribution_order`,
  :func:`changes`);
- the table of docs/architecture.md (:func:`markdown_table`; a test holds the page to it).

So a new mechanism is one row here plus its physics (the setting it drives, the code that
reads that setting). With a mechanism off, results are those of the revision before it
existed, bit for bit (tests/test_reference.py).

Two mechanisms had older scenario keys, which files may still use: ``solver.vehicle_model
= "moving_force"`` for ``vehicle_bridge_interaction = false`` and ``aero.linearised =
true`` for ``nonlinear_deck_forces = false`` (:data:`OLDER_KEYS`). They are read once, as
the mechanism, when a scenario is validated, and are not kept: the mechanism is the one
switch the run reads.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import parameters as P

__all__ = [
    "MECHANISMS",
    "OLDER_KEYS",
    "QUASI_STEADY_ONLY",
    "Mechanism",
    "attribution_order",
    "changes",
    "config_fields",
    "markdown_table",
    "solver_flags",
]


@dataclass(frozen=True)
class Mechanism:
    """One physical mechanism that can be switched off.

    Attributes
    ----------
    name : str
        Its scenario key under ``[mechanisms]``.
    default : bool
        On or off by default (a named figure of bridgesim.parameters where it is graded).
    setting : str or None
        The ``coupling.SolverSettings`` field it drives (None: it switches an input builder
        instead, as ``traffic_deck_aerodynamics`` does).
    setting_when_on : bool
        The setting's value with the mechanism on (False where the setting names the
        simpler model, e.g. ``moving_force``).
    needs_traffic : bool
        The setting is on only in runs with vehicles.
    attribution_step : int or None
        Its place in the attribution's order (1 first), or None when the attribution does
        not switch it.
    changes : tuple of str
        Which of "W" and "T" it changes (WT always): what a step of the attribution reruns.
    description : str
        What it is, and what is left with it off.
    """

    name: str
    default: bool
    setting: str | None
    setting_when_on: bool
    needs_traffic: bool
    attribution_step: int | None
    changes: tuple
    description: str


#: every mechanism, in the order of the scenario's ``[mechanisms]`` section
MECHANISMS = (
    Mechanism(
        "unilateral_tyre_contact",
        P.UNILATERAL_TYRE_CONTACT,
        "unilateral_contact",
        True,
        False,
        None,
        ("T",),
        "tyres cannot pull: a wheel whose tyre would be in tension leaves the road (off: bilateral contact, "
        "the linear tyre)",
    ),
    Mechanism(
        "vehicle_aerodynamics",
        P.VEHICLE_AERODYNAMICS,
        "vehicle_aero",
        True,
        True,
        3,
        ("T",),
        "aerodynamic loads on the vehicles from the relative wind, into the deck through the tyres "
        "(bridgesim.vehicles.vehicle_aero); off by default while its coefficients are assumed "
        "(parameters.VEHICLE_AERO)",
    ),
    Mechanism(
        "vehicle_bridge_interaction",
        True,
        "moving_force",
        False,
        False,
        1,
        ("T",),
        "the vehicles' mass, suspension and tyres on the deck, and the road roughness under them (off: their "
        'static axle loads as moving forces; older key solver.vehicle_model = "moving_force")',
    ),
    Mechanism(
        "nonlinear_deck_forces",
        True,
        "linearised_aero",
        False,
        False,
        2,
        ("W",),
        "the full non-linear quasi-steady deck forces (off: their first-order expansion about the mean state; "
        "older key aero.linearised = true)",
    ),
    Mechanism(
        "traffic_deck_aerodynamics",
        P.TRAFFIC_DECK_AERODYNAMICS,
        None,
        True,
        True,
        4,
        (),
        "the deck's static coefficients change with the vehicles on it, by side and class "
        "(bridgesim.traffic.traffic_aero); off by default while its increments are assumed "
        "(parameters.TRAFFIC_DECK_AERO)",
    ),
)

#: the mechanisms the unsteady deck model (``aero.model = "unsteady"``, bridgesim.bridge.unsteady)
#: does not carry: the deck's coefficient increments with traffic are quasi-steady (a
#: scenario with the unsteady model refuses them; its attribution leaves their step out)
QUASI_STEADY_ONLY = ("traffic_deck_aerodynamics",)

#: older scenario keys of two mechanisms: (section, key, mechanism, {old value: mechanism on})
OLDER_KEYS = (
    ("solver", "vehicle_model", "vehicle_bridge_interaction", {"dynamic": True, "moving_force": False}),
    ("aero", "linearised", "nonlinear_deck_forces", {False: True, True: False}),
)


def _by_name(table) -> dict:
    names = [m.name for m in table]
    if len(set(names)) != len(names):
        raise ValueError(f"mechanisms declared twice: {sorted(n for n in names if names.count(n) > 1)}")
    return {m.name: m for m in table}


def config_fields(table=MECHANISMS) -> dict:
    """The scenario section's fields: name -> (bool, default), for pydantic's create_model."""
    return {name: (bool, m.default) for name, m in _by_name(table).items()}


def solver_flags(switches, has_traffic: bool, table=MECHANISMS) -> dict:
    """The ``coupling.SolverSettings`` fields the mechanisms drive, from a scenario's switches.

    Parameters
    ----------
    switches : object or dict
        The scenario's ``mechanisms`` section (attributes by name) or a dict.
    has_traffic : bool
        Whether the run has vehicles (a setting that needs them is off without).
    table : sequence of Mechanism

    Returns
    -------
    dict
        Setting name -> value.
    """
    get = switches.get if isinstance(switches, dict) else lambda name: getattr(switches, name)
    flags = {}
    for m in table:
        if m.setting is None:
            continue
        on = bool(get(m.name))
        flags[m.setting] = (on if m.setting_when_on else not on) and (has_traffic or not m.needs_traffic)
    return flags


def attribution_order(table=MECHANISMS) -> tuple:
    """The names of the mechanisms the attribution switches on, in its order."""
    steps = sorted((m.attribution_step, m.name) for m in table if m.attribution_step is not None)
    if [s for s, _ in steps] != list(range(1, len(steps) + 1)):
        raise ValueError(f"attribution steps must be 1..{len(steps)}, once each; got {[s for s, _ in steps]}")
    return tuple(name for _, name in steps)


def changes(run: str, table=MECHANISMS) -> tuple:
    """The mechanisms (by name) that change a ``run`` ("W" or "T") of the attribution."""
    return tuple(m.name for m in table if run in m.changes)


def markdown_table(table=MECHANISMS) -> str:
    """The mechanisms as the Markdown table of docs/architecture.md."""
    rows = [
        "| `[mechanisms]` key | default | solver setting | attribution step | changes | what it is |",
        "|---|---|---|---|---|---|",
    ]
    for m in table:
        setting = f"`{m.setting}`" if m.setting else "(an input)"
        step = str(m.attribution_step) if m.attribution_step is not None else "-"
        changed = ", ".join(("WT", *m.changes))
        rows.append(f"| `{m.name}` | {str(m.default).lower()} | {setting} | {step} | {changed} | {m.description} |")
    return "\n".join(rows)
