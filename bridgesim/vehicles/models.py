"""Vehicle models: 3D multi-body, multi-wheel-station linear models of five classes.

Each body has bounce ``z`` (up +), pitch ``theta`` (nose-up +) and roll ``phi`` (right-hand
about the direction of travel: the left side rises for ``phi > 0``); each wheel station
(left or right end of an axle) has one vertical DOF ``w``. A body point at ``xi`` forward
of the body's centre of mass and ``eta`` to the left of its centreline moves vertically by
``z + xi theta + eta phi``. Between that point and the wheel sit the suspension spring and
damper (``k_s``, ``c_s``); between wheel and road the tyre (``k_t``, ``c_t``). Car, van and
bus: one body, two axles, 7 DOF. Articulated truck: tractor and semitrailer joined at the
kingpin with vertical and roll continuity (``z_2`` and ``phi_2`` eliminated), five axles:
4 body DOF + 10 wheel DOF = 14 DOF. With ``fifth_wheel_roll_stiffness`` [N m/rad] given
(a scenario override of the class), the semitrailer's roll ``phi_2`` is a DOF of its own,
joined to the tractor's by that roll spring (0: the fifth wheel free in roll), 15 DOF.

Equations (displacements from the unstretched springs, absolute)::

    M u'' + C u' + K u = g_load + B_t (k_t r + c_t r')

``g_load`` is gravity, ``r`` the road height under each wheel, ``B_t`` places each tyre force
on its wheel DOF. Tyre contact force (compressive +): ``F = k_t (r - w) + c_t (r' - w')``;
wheels stay in contact, a negative force is counted by the solver, not prevented.

Parameters come from :data:`bridgesim.parameters.VEHICLE_MODELS` and can be overridden per
class; each body's centre of mass is placed to meet the static axle-load targets.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import eigh
from scipy.optimize import brentq

from .. import parameters as P


class VehicleError(ValueError):
    """Vehicle parameters that do not make a valid model; the message names the problem."""


@dataclass
class VehicleModel:
    """A built vehicle: matrices, loads and wheel geometry (SI units).

    Attributes
    ----------
    name : str
        Class name (one of :data:`bridgesim.parameters.VEHICLE_CLASSES`).
    length : float
        Overall length [m].
    M, C, K : ndarray
        (n, n) mass [kg, kg m^2], damping [N s/m, N m s/rad] and stiffness [N/m, N m/rad]
        in the model's DOFs (bounce, pitch, roll of each body, then one vertical DOF per
        wheel station).
    gravity_load : ndarray
        (n,) generalised static loads [N, N m]: gravity, plus the levelling preload of
        load-sharing axle groups (see :func:`build`), which vanishes with gravity.
    wheel_dof : ndarray
        (nw,) index of each wheel station's DOF.
    wheel_behind_front : ndarray
        (nw,) axle distance behind the front bumper [m].
    wheel_left_offset : ndarray
        (nw,) lateral offset of the wheel, + to the left of travel [m].
    k_t, c_t : ndarray
        (nw,) tyre stiffness [N/m] and damping [N s/m].
    axle_of_wheel : ndarray
        (nw,) axle index of each wheel station.
    axle_group : tuple of str
        Group name per axle ("steer", "drive", "tridem", or "axleN").
    transform : ndarray
        (n_full, n) map to the unconstrained body + wheel coordinates.
    dof_kind : tuple of str
        (n_full,) 'z', 'theta', 'phi' or 'wheel' for each full coordinate.
    full_mass : ndarray
        (n_full,) mass or inertia of each full coordinate [kg or kg m^2].
    params : dict
        The parameter set the model was built from (centres of mass placed).
    """

    name: str
    length: float
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    gravity_load: np.ndarray
    wheel_dof: np.ndarray
    wheel_behind_front: np.ndarray
    wheel_left_offset: np.ndarray
    k_t: np.ndarray
    c_t: np.ndarray
    axle_of_wheel: np.ndarray
    axle_group: tuple
    transform: np.ndarray
    dof_kind: tuple
    full_mass: np.ndarray
    params: dict = field(default_factory=dict)

    @property
    def n_dof(self) -> int:
        """Number of DOFs n of the (constrained) model."""
        return self.M.shape[0]

    @property
    def n_wheels(self) -> int:
        """Number of wheel stations nw (two per axle)."""
        return self.wheel_dof.size

    @property
    def unit_of_wheel(self) -> np.ndarray:
        """(nw,) unit of each wheel station: 0 under the first body (the tractor, or the
        only body), 1 under the semitrailer.

        Examples
        --------
        >>> build("truck_unloaded").unit_of_wheel.tolist()
        [0, 0, 0, 0, 1, 1, 1, 1, 1, 1]
        """
        axles = self.params.get("axles", [])
        return np.array([axles[a].get("body", 0) for a in self.axle_of_wheel], dtype=np.int64)

    @property
    def units_free_in_roll(self) -> bool:
        """Whether the fifth wheel is free in roll (``fifth_wheel_roll_stiffness`` 0): each
        unit then stands on its own axles only."""
        k5 = self.params.get("fifth_wheel_roll_stiffness", P.FIFTH_WHEEL_ROLL_STIFFNESS_NM_PER_RAD)
        return k5 is not None and float(k5) == 0.0

    @property
    def unit_tip_lift(self) -> float:
        """Lift of a unit's windward wheels at which a unit free in roll has tipped [m]
        (``unit_tip_lift``, default parameters.UNIT_TIP_LIFT_M)."""
        return float(self.params.get("unit_tip_lift", P.UNIT_TIP_LIFT_M))

    @property
    def mass_kg(self) -> float:
        """Total mass, sprung and unsprung [kg].

        Examples
        --------
        >>> build("car").mass_kg  # 1300 kg body + 4 x 40 kg wheel stations
        1460.0
        """
        return float(np.sum(self.full_mass[[k in ("z", "wheel") for k in self.dof_kind]]))

    def tyre_input(self, r, r_dot):
        """Generalised road forces B_t (k_t r + c_t r').

        Parameters
        ----------
        r : ndarray
            (nw,) road height under each wheel (up +) [m].
        r_dot : ndarray
            (nw,) its rate [m/s].

        Returns
        -------
        ndarray
            (n,) generalised forces [N].
        """
        f = np.zeros(self.n_dof)
        np.add.at(f, self.wheel_dof, self.k_t * r + self.c_t * r_dot)
        return f

    def static_state(self, road_heights=None) -> np.ndarray:
        """Displacements in static equilibrium under gravity on the given road.

        Parameters
        ----------
        road_heights : array_like, optional
            (nw,) road height under each wheel [m]; default a flat road at 0.

        Returns
        -------
        ndarray
            (n,) displacements from the unstretched springs [m, rad].
        """
        r = np.zeros(self.n_wheels) if road_heights is None else np.asarray(road_heights, dtype=float)
        return np.linalg.solve(self.K, self.gravity_load + self.tyre_input(r, np.zeros_like(r)))

    def contact_forces(self, u, u_dot, r, r_dot):
        """Tyre forces F = k_t (r - w) + c_t (r' - w') per wheel station.

        Parameters
        ----------
        u, u_dot : ndarray
            (n,) displacements [m, rad] and velocities [m/s, rad/s].
        r, r_dot : ndarray
            (nw,) road height [m] and its rate [m/s] under each wheel.

        Returns
        -------
        ndarray
            (nw,) contact forces, compressive + [N].
        """
        return self.k_t * (r - u[self.wheel_dof]) + self.c_t * (r_dot - u_dot[self.wheel_dof])

    def static_axle_loads(self) -> np.ndarray:
        """Static load of each axle on a flat road, as mass [kg].

        Examples
        --------
        >>> build("car").static_axle_loads().round().tolist()  # 55 % on the front axle
        [803.0, 657.0]
        """
        u = self.static_state()
        f = self.contact_forces(u, np.zeros_like(u), np.zeros(self.n_wheels), np.zeros(self.n_wheels))
        return np.bincount(self.axle_of_wheel, weights=f) / P.GRAVITY

    def group_loads(self) -> dict:
        """Static load of each axle group on a flat road, as mass [kg], by group name."""
        loads = self.static_axle_loads()
        out: dict = {}
        for g, value in zip(self.axle_group, loads):
            out[g] = out.get(g, 0.0) + value
        return out

    def modes(self):
        """Undamped natural frequencies, mode shapes and each mode's kind.

        Kind: the coordinate type ('bounce', 'pitch', 'roll', 'wheel hop') holding the
        largest share of the mode's kinetic energy in the unconstrained coordinates.

        Returns
        -------
        f : ndarray
            (n,) frequencies [Hz], ascending.
        shapes : ndarray
            (n, n) mass-normalised mode shapes in the model's DOFs (columns).
        kinds : list of str
            (n,) kind of each mode.
        """
        lam, vec = eigh(self.K, self.M)
        f = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
        full = self.transform @ vec
        energy = self.full_mass[:, None] * full**2
        names = {"z": "bounce", "theta": "pitch", "phi": "roll", "wheel": "wheel hop"}
        kinds = []
        for j in range(vec.shape[1]):
            shares = {}
            for k, e in zip(self.dof_kind, energy[:, j]):
                shares[names[k]] = shares.get(names[k], 0.0) + e
            kinds.append(max(shares, key=shares.get))
        return f, vec, kinds

    def mode_table(self) -> list:
        """Every mode with its frequency, kind and the body (or wheels) that carries it.

        Returns
        -------
        list of dict
            ``f_hz`` [Hz], ``kind`` (as :meth:`modes`) and ``part``: "body 0" (the tractor
            of an articulated truck, or the only body), "body 1" (the semitrailer) or
            "wheels", whichever holds the largest share of the mode's kinetic energy.

        Examples
        --------
        >>> [(round(m["f_hz"], 2), m["kind"], m["part"]) for m in build("truck_unloaded").mode_table()[:3]]
        [(1.25, 'bounce', 'body 0'), (1.83, 'roll', 'body 1'), (2.1, 'pitch', 'body 1')]
        """
        f, vec, kinds = self.modes()
        energy = self.full_mass[:, None] * (self.transform @ vec) ** 2
        parts = [f"body {k // 3}" if kind != "wheel" else "wheels" for k, kind in enumerate(self.dof_kind)]
        names = sorted(set(parts))
        table = []
        for j in range(f.size):
            share = {p: energy[[q == p for q in parts], j].sum() for p in names}
            table.append({"f_hz": float(f[j]), "kind": kinds[j], "part": max(share, key=share.get)})
        return table

    def with_unsprung_masses(self, per_axle) -> VehicleModel:
        """A copy with the unsprung mass of each axle set (kg per wheel station).

        Parameters
        ----------
        per_axle : array_like
            One unsprung mass per axle [kg]; centres of mass are not moved.

        Returns
        -------
        VehicleModel
        """
        params = copy.deepcopy(self.params)
        for axle, m in zip(params["axles"], per_axle):
            axle["m_u"] = float(m)
        return build(self.name, params, place_cg=False)


# ---------------------------------------------------------------------------------------
def _check(name: str, params: dict) -> None:
    where = f"vehicle {name!r}"
    length = params.get("length", 0.0)
    if not length > 0:
        raise VehicleError(f"{where}: length must be positive")
    bodies, axles = params["bodies"], params["axles"]
    if len(bodies) not in (1, 2):
        raise VehicleError(f"{where}: one body, or two joined at a kingpin")
    for b, body in enumerate(bodies):
        for key in ("mass", "I_pitch", "I_roll"):
            if not body.get(key, 0) > 0:
                raise VehicleError(f"{where}: body {b} {key} must be positive, got {body.get(key)}")
    if len(axles) < 2:
        raise VehicleError(f"{where}: at least two axles")
    for a, axle in enumerate(axles):
        for key in ("m_u", "k_s", "k_t", "track"):
            if not axle.get(key, 0) > 0:
                raise VehicleError(f"{where}: axle {a} {key} must be positive, got {axle.get(key)}")
        for key in ("c_s",):
            if axle.get(key, 0) < 0:
                raise VehicleError(f"{where}: axle {a} {key} must not be negative")
        if not 0.0 <= axle["x"] <= length:
            raise VehicleError(
                f"{where}: axle {a} at {axle['x']} m behind the front is outside the vehicle (length {length} m)"
            )
        if axle.get("body", 0) >= len(bodies):
            raise VehicleError(f"{where}: axle {a} refers to body {axle.get('body')} that does not exist")
    k5 = params.get("fifth_wheel_roll_stiffness", P.FIFTH_WHEEL_ROLL_STIFFNESS_NM_PER_RAD)
    if k5 is not None and (len(bodies) != 2 or not k5 >= 0):
        raise VehicleError(
            f"{where}: fifth_wheel_roll_stiffness = {k5!r}: allowed a number >= 0 [N m/rad] on a two-body vehicle"
        )
    h5 = params.get("fifth_wheel_height")
    if h5 is not None and (len(bodies) != 2 or not 0.0 <= h5 <= 3.0):
        raise VehicleError(f"{where}: fifth_wheel_height = {h5!r}: allowed 0-3 [m] on a two-body vehicle")
    lift = params.get("unit_tip_lift")
    if lift is not None and (len(bodies) != 2 or not 0.0 <= lift <= 0.5):
        raise VehicleError(f"{where}: unit_tip_lift = {lift!r}: allowed 0-0.5 [m] on a two-body vehicle")
    if len(bodies) == 2:
        k = params.get("kingpin")
        if k is None or not 0 < k < length:
            raise VehicleError(f"{where}: two bodies need a kingpin inside the vehicle")
        for b in (0, 1):
            if not any(ax.get("body", 0) == b for ax in axles):
                raise VehicleError(f"{where}: body {b} has no axle")


def _assemble(params: dict):
    """Full (unconstrained) matrices and the constraint transform."""
    bodies, axles = params["bodies"], params["axles"]
    nb = len(bodies)
    n_wheels = 2 * len(axles)
    n_full = 3 * nb + n_wheels
    K = np.zeros((n_full, n_full))
    C = np.zeros((n_full, n_full))
    mass = np.zeros(n_full)
    kinds = []
    for b, body in enumerate(bodies):
        mass[3 * b : 3 * b + 3] = body["mass"], body["I_pitch"], body["I_roll"]
        kinds += ["z", "theta", "phi"]
    kinds += ["wheel"] * n_wheels
    wheel_dof, behind, left, kt, ct, axle_of = [], [], [], [], [], []
    arms = np.zeros((len(axles), n_full))  # suspension line of each axle (both wheels)
    for a, axle in enumerate(axles):
        b = axle.get("body", 0)
        xi = bodies[b]["cg"] - axle["x"]  # forward of the body's centre of mass
        for side in (+1, -1):  # left, right
            eta = side * axle["track"] / 2
            w = 3 * nb + len(wheel_dof)
            arm = np.zeros(n_full)
            arm[3 * b : 3 * b + 3] = 1.0, xi, eta
            arm[w] = -1.0
            K += axle["k_s"] * np.outer(arm, arm)
            arms[a] += arm
            C += axle["c_s"] * np.outer(arm, arm)
            K[w, w] += axle["k_t"]
            c_tyre = axle.get("c_t", P.TYRE_DAMPING)
            C[w, w] += c_tyre
            mass[w] = axle["m_u"]
            wheel_dof.append(w)
            behind.append(axle["x"])
            left.append(eta)
            kt.append(axle["k_t"])
            ct.append(c_tyre)
            axle_of.append(a)
    T = np.eye(n_full)
    keep = list(range(n_full))
    if nb == 2:
        # z2 = z1 + xi_k1 theta1 - xi_k2 theta2 (kingpin continuity); phi2 = phi1 with the
        # fifth wheel rigid in roll (the default), else phi2 a DOF of its own and a roll
        # spring k5 between the bodies (0: free in roll, each unit on its own axles)
        xk1 = bodies[0]["cg"] - params["kingpin"]
        xk2 = bodies[1]["cg"] - params["kingpin"]
        k5 = params.get("fifth_wheel_roll_stiffness", P.FIFTH_WHEEL_ROLL_STIFFNESS_NM_PER_RAD)
        keep = [0, 1, 2, 4] + ([] if k5 is None else [5]) + list(range(6, n_full))
        T = np.zeros((n_full, len(keep)))
        for col, dof in enumerate(keep):
            T[dof, col] = 1.0
        T[3, 0], T[3, 1], T[3, 3] = 1.0, xk1, -xk2
        if k5 is None:
            T[5, 2] = 1.0
        else:
            spring = np.zeros(n_full)
            spring[2], spring[5] = 1.0, -1.0
            K += float(k5) * np.outer(spring, spring)
    g_full = -P.GRAVITY * mass * np.array([k in ("z", "wheel") for k in kinds])
    Mr = T.T @ np.diag(mass) @ T
    wheel_red = np.array([keep.index(w) for w in wheel_dof])  # wheels are never constrained
    return dict(
        M=Mr,
        C=T.T @ C @ T,
        K=T.T @ K @ T,
        g=T.T @ g_full,
        arms=arms @ T,
        T=T,
        mass=mass,
        kinds=tuple(kinds),
        wheel_dof=wheel_red,
        behind=np.array(behind),
        left=np.array(left),
        kt=np.array(kt),
        ct=np.array(ct),
        axle_of=np.array(axle_of),
    )


def _levelling_preload(parts: dict, groups) -> np.ndarray:
    """Suspension preloads that make the axles of each multi-axle group share its load.

    Tandem and tridem suspensions are load-sharing (walking beams, air springs with
    levelling valves); with independent linear springs a rigid trailer would instead load
    its axles by their distance from the kingpin, leaving the rearmost axle of an empty
    semitrailer almost unloaded. A preload p_a along each axle's suspension line, with
    zero sum over the group, equalises the static axle loads without touching the
    stiffness (so the dynamics are unchanged). Returns the generalised preload forces.
    """
    K, g, arms = parts["K"], parts["g"], parts["arms"]
    wheel_dof, kt, axle_of = parts["wheel_dof"], parts["kt"], parts["axle_of"]
    n_axles = arms.shape[0]

    def axle_loads(force):
        u = np.linalg.solve(K, force)
        return np.bincount(axle_of, weights=-kt * u[wheel_dof], minlength=n_axles)

    base = axle_loads(g)
    members = {}
    for a, name in enumerate(groups):
        members.setdefault(name, []).append(a)
    multi = [m for m in members.values() if len(m) > 1]
    if not multi:
        return np.zeros_like(g)
    unknown = [a for m in multi for a in m]
    # each unit preload pushes the body up and the wheels down along the axle's line
    sens = np.stack([axle_loads(arms[a]) for a in unknown], axis=1)
    rows, rhs = [], []
    for m in multi:
        for a in m[1:]:  # equal loads within the group
            rows.append(sens[m[0]] - sens[a])
            rhs.append(base[a] - base[m[0]])
        rows.append(np.array([1.0 if u in m else 0.0 for u in unknown]))  # zero net preload
        rhs.append(0.0)
    p = np.linalg.solve(np.array(rows), np.array(rhs))
    return sum(pi * arms[a] for pi, a in zip(p, unknown))


def _place_cg(name: str, params: dict) -> None:
    """Put each body's centre of mass where the static axle-load targets are met."""
    bodies, axles = params["bodies"], params["axles"]
    if len(bodies) == 1:
        share = P.FRONT_AXLE_SHARE.get(name, 0.5) if "front_share" not in params else params["front_share"]
        x1, x2 = axles[0]["x"], axles[-1]["x"]
        total = bodies[0]["mass"] + 2 * sum(a["m_u"] for a in axles)
        front_sprung = share * total - 2 * axles[0]["m_u"]
        bodies[0]["cg"] = x2 - front_sprung * (x2 - x1) / bodies[0]["mass"]
        return
    bodies[0]["cg"] = params.get("tractor_cg", P.TRACTOR_CG_BEHIND_FRONT_M)
    target = params.get("tridem_target_kg", P.TRUCK_AXLE_TARGETS_KG.get(name, (0, 0, None))[2])
    if target is None:
        bodies[1]["cg"] = params.get("trailer_cg", 0.5 * (params["kingpin"] + axles[-1]["x"]))
        return

    def miss(cg):
        bodies[1]["cg"] = cg
        return build(name, params, place_cg=False).group_loads()["tridem"] - target

    bodies[1]["cg"] = brentq(miss, params["kingpin"] + 1e-3, axles[-1]["x"] + 5.0, xtol=1e-10)


def build(name: str, params: dict | None = None, place_cg: bool = True) -> VehicleModel:
    """Build the model of vehicle class ``name`` (parameters default to the reference set).

    Parameters
    ----------
    name : str
        Vehicle class ("car", "van", "bus", "truck_unloaded", "truck_loaded").
    params : dict, optional
        Parameter set in the layout of :data:`bridgesim.parameters.VEHICLE_MODELS`
        (masses [kg], inertias [kg m^2], axle positions behind the front bumper [m],
        stiffnesses [N/m], damping [N s/m], track [m]); default the reference set.
    place_cg : bool
        Place each body's centre of mass to meet the static axle-load targets
        (:data:`bridgesim.parameters.FRONT_AXLE_SHARE`, ``TRUCK_AXLE_TARGETS_KG``);
        otherwise every body must carry a ``cg`` [m behind the front bumper].

    Returns
    -------
    VehicleModel

    Raises
    ------
    VehicleError
        Unknown class or invalid parameters; the message names the vehicle and value.

    Examples
    --------
    >>> truck = build("truck_loaded")
    >>> truck.n_dof, truck.n_wheels
    (14, 10)
    >>> round(truck.group_loads()["tridem"])  # the tridem target [kg]
    21600
    """
    if params is None:
        if name not in P.VEHICLE_MODELS:
            raise VehicleError(f"unknown vehicle class {name!r}; known: {sorted(P.VEHICLE_MODELS)}")
        params = P.VEHICLE_MODELS[name]
    params = copy.deepcopy(params)
    _check(name, params)
    if place_cg:
        _place_cg(name, params)
    for b, body in enumerate(params["bodies"]):
        if "cg" not in body:
            raise VehicleError(f"vehicle {name!r}: body {b} has no centre of mass position")
    parts = _assemble(params)
    for label, mat in (("mass", parts["M"]), ("stiffness", parts["K"])):
        try:
            np.linalg.cholesky(mat)
        except np.linalg.LinAlgError:
            raise VehicleError(
                f"vehicle {name!r}: the {label} matrix is not positive definite "
                "(a body or wheel without support, or a non-physical parameter)"
            ) from None
    if np.min(np.linalg.eigvalsh(parts["C"])) < -1e-9 * np.abs(parts["C"]).max():
        raise VehicleError(f"vehicle {name!r}: the damping matrix is not positive semi-definite")
    groups = tuple(a.get("group", f"axle{i + 1}") for i, a in enumerate(params["axles"]))
    parts["g"] = parts["g"] + _levelling_preload(parts, groups)
    return VehicleModel(
        name=name,
        length=params["length"],
        M=parts["M"],
        C=parts["C"],
        K=parts["K"],
        gravity_load=parts["g"],
        wheel_dof=parts["wheel_dof"],
        wheel_behind_front=parts["behind"],
        wheel_left_offset=parts["left"],
        k_t=parts["kt"],
        c_t=parts["ct"],
        axle_of_wheel=parts["axle_of"],
        axle_group=groups,
        transform=parts["T"],
        dof_kind=parts["kinds"],
        full_mass=parts["mass"],
        params=params,
    )


def default_fleet() -> dict:
    """The reference model of every class.

    Returns
    -------
    dict
        {class name: VehicleModel}, in the class order.
    """
    return {name: build(name) for name in P.VEHICLE_CLASSES}


def sample_unsprung_masses(
    model: VehicleModel, n: int, rng: np.random.Generator, rel_sd: float = P.UNSPRUNG_MASS_REL_SD
) -> np.ndarray:
    """Unsprung masses sampled uniformly with standard deviation ``rel_sd`` of the mean.

    Uniform on mean (1 +- sqrt(3) rel_sd), as in the study.

    Parameters
    ----------
    model : VehicleModel
        Its axles' unsprung masses are the means [kg per wheel station].
    n : int
        Number of samples.
    rng : numpy.random.Generator
    rel_sd : float
        Relative standard deviation [-].

    Returns
    -------
    ndarray
        (n, axles) unsprung masses [kg per wheel station].
    """
    mean = np.array([a["m_u"] for a in model.params["axles"]])
    half = np.sqrt(3.0) * rel_sd
    return mean * rng.uniform(1 - half, 1 + half, size=(n, mean.size))


def sample_parameters(params: dict, rng: np.random.Generator, rel_sd: float, keys=("k_s", "c_s", "k_t")) -> dict:
    """A copy of a parameter set with the axle ``keys`` varied the same way (uniform).

    Parameters
    ----------
    params : dict
        Parameter set (layout of :data:`bridgesim.parameters.VEHICLE_MODELS`).
    rng : numpy.random.Generator
    rel_sd : float
        Relative standard deviation of each value [-] (uniform on 1 +- sqrt(3) rel_sd).
    keys : tuple of str
        Axle entries to vary (suspension stiffness [N/m], damping [N s/m], tyre
        stiffness [N/m] by default).

    Returns
    -------
    dict
    """
    out = copy.deepcopy(params)
    half = np.sqrt(3.0) * rel_sd
    for axle in out["axles"]:
        for key in keys:
            axle[key] = float(axle[key] * rng.uniform(1 - half, 1 + half))
    return out


def newmark(M, C, K, force, u0, v0, dt):
    """Average-acceleration Newmark for M u'' + C u' + K u = force[k] (k = 0..n-1).

    Unconditionally stable, second order, no numerical damping (Newmark 1959).

    Parameters
    ----------
    M, C, K : ndarray
        (dof, dof) mass, damping and stiffness matrices (consistent SI units).
    force : ndarray
        (n, dof) load at each time step [N].
    u0, v0 : ndarray
        (dof,) initial displacement [m] and velocity [m/s]; the initial acceleration is
        made consistent with ``force[0]``.
    dt : float
        Time step [s].

    Returns
    -------
    u, v : ndarray
        Displacements [m] and velocities [m/s], (n, dof) each.
    """
    force = np.asarray(force, dtype=float)
    n = force.shape[0]
    u = np.zeros((n, u0.size))
    v = np.zeros_like(u)
    u[0], v[0] = u0, v0
    a = np.linalg.solve(M, force[0] - C @ v0 - K @ u0)
    a0, a1 = 4.0 / dt**2, 2.0 / dt
    k_eff = K + a0 * M + a1 * C
    lu = np.linalg.inv(k_eff)
    for k in range(1, n):
        rhs = force[k] + M @ (a0 * u[k - 1] + 4.0 / dt * v[k - 1] + a) + C @ (a1 * u[k - 1] + v[k - 1])
        u[k] = lu @ rhs
        v[k] = a1 * (u[k] - u[k - 1]) - v[k - 1]
        a = a0 * (u[k] - u[k - 1]) - 4.0 / dt * v[k - 1] - a
    return u, v


@dataclass(frozen=True)
class NewmarkOperators:
    """One vehicle's average-acceleration Newmark step with its tyre inputs kept apart.

    With ``A = K + (4/dt^2) M + (2/dt) C`` the step is
    ``u_new = A^-1 g + (A^-1 M) va + (A^-1 C) vc + A^-1 B_t g_w``, where
    ``va = (4/dt^2) u + (4/dt) u' + u''`` and ``vc = (2/dt) u + u'`` come from the last
    state and ``g_w = k_t r + c_t r'`` are the tyre inputs (Newmark 1959; the coupled
    solver iterates on ``g_w`` only). The arrays are packed as the kernel reads them:
    ``PT`` = (A^-1 M)^T and ``RT`` = (A^-1 C)^T row by row (column-major operators),
    ``AwT`` the wheel columns of A^-1 as rows, ``Zw`` its wheel rows and columns.

    Attributes
    ----------
    dt : float
        Structural step [s].
    PT, RT : ndarray (n_dof * n_dof,)
    cg : ndarray (n_dof,)
        A^-1 g [m, rad].
    AwT : ndarray (n_wheels * n_dof,)
    Zw : ndarray (n_wheels * n_wheels,)
        Wheel compliance of the step [m/N].
    """

    dt: float
    PT: np.ndarray
    RT: np.ndarray
    cg: np.ndarray
    AwT: np.ndarray
    Zw: np.ndarray

    def predict(self, u, ud, ua) -> np.ndarray:
        """The next displacement without tyre inputs: ``cg + PT^T va + RT^T vc`` [m, rad]."""
        n, dt = self.cg.size, self.dt
        va = 4.0 / dt**2 * u + 4.0 / dt * ud + ua
        vc = 2.0 / dt * u + ud
        return self.cg + self.PT.reshape(n, n).T @ va + self.RT.reshape(n, n).T @ vc

    def step(self, u, ud, ua, g_w):
        """One full step with tyre inputs ``g_w`` [N]; returns (u, u', u'') at its end."""
        n, dt = self.cg.size, self.dt
        un = self.predict(u, ud, ua) + self.AwT.reshape(-1, n).T @ g_w
        udn = 2.0 / dt * (un - u) - ud
        uan = 4.0 / dt**2 * (un - u) - 4.0 / dt * ud - ua
        return un, udn, uan


def newmark_step_matrix(M, C, K, dt: float) -> np.ndarray:
    """A = K + (4/dt^2) M + (2/dt) C, the matrix of one average-acceleration Newmark step."""
    return K + 4.0 / dt**2 * M + 2.0 / dt * C


def newmark_operators(M, C, K, gravity_load, wheel_dof, dt: float) -> NewmarkOperators:
    """The packed Newmark operators of one vehicle for structural step ``dt`` [s].

    Parameters
    ----------
    M, C, K : ndarray (n_dof, n_dof)
        Mass [kg, kg m^2], damping [N s/m] and stiffness [N/m] matrices (tyres included).
    gravity_load : ndarray (n_dof,)
        Constant load g [N, N m] (weight, levelling preload).
    wheel_dof : ndarray of int (n_wheels,)
        The DOF each tyre acts on.
    dt : float
        Structural step [s].

    Returns
    -------
    NewmarkOperators
    """
    Ainv = np.linalg.inv(newmark_step_matrix(M, C, K, dt))
    return NewmarkOperators(
        dt=float(dt),
        PT=(Ainv @ M).T.ravel(),
        RT=(Ainv @ C).T.ravel(),
        cg=Ainv @ gravity_load,
        AwT=Ainv[:, wheel_dof].T.ravel(),
        Zw=Ainv[np.ix_(wheel_dof, wheel_dof)].ravel(),
    )
