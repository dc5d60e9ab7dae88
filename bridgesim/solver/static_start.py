"""The static start: bridge, mean wind and vehicles in equilibrium, with consistent accelerations.

A realisation starts from the static equilibrium of the bridge under the mean wind and
the vehicles present, and every vehicle entering later starts in static equilibrium on
the road under it. Newmark's second order needs consistent start accelerations too: the
tyre dampers see the road's rate (roughness slope times speed, deck motion) and the deck
sees the turbulence at the start time, so the accelerations are not zero.

The functions here read a :class:`bridgesim.solver.coupling.CoupledRun`'s state and write its
start state; they never step it.
"""

from __future__ import annotations

import numpy as np

from ..vehicles.vehicle_aero import coefficients_at, relative_wind
from .kernel import AeroMode, DivergenceError, _wind_point_bracket, wheel_shapes


def road_under(run, slot: int, x: float, y: float, q, qd=None, speed: float = 0.0):
    """Road height and its rate under a vehicle's wheels.

    Parameters
    ----------
    run : CoupledRun
    slot : int
        The vehicle's slot in the pool.
    x, y : float
        Front bumper position along the deck and the centreline's lateral offset [m].
    q, qd : ndarray
        Modal state (qd None: the deck at rest).
    speed : float
        Signed speed along x [m/s].

    Returns
    -------
    r : ndarray (wheels,)
        Roughness plus deck height under each wheel [m].
    rdot : ndarray (wheels,)
        Its rate [m/s].
    phis : ndarray (wheels, modes)
        The wheels' deck shapes Phi = phi_h - y phi_alpha, for projecting tyre forces.
    """
    f = run.fleet
    n = f.nw[slot]
    xw = x - f.dsign[slot] * f.behind[slot, :n]
    yw = y + f.dsign[slot] * f.left[slot, :n]
    r, slope = run.road.at(xw, yw)
    rdot = speed * slope
    nm = run.model.n_modes
    phis = np.zeros((xw.size, nm))
    dphi = np.zeros(nm)
    for k in range(xw.size):
        if wheel_shapes(xw[k], yw[k], run.xs, run.sh_v, run.sdh_v, run.sa_v, run.vmodes, phis[k], dphi):
            r[k] += phis[k] @ q
            rdot[k] += speed * (dphi @ q) + (0.0 if qd is None else phis[k] @ qd)
    return r, rdot, phis


def vehicle_aero_loads(run, slot: int, x: float, y: float, speed: float, qd=None):
    """The aerodynamic loads on a vehicle at ``run.t``, as the kernel forms them.

    Returns
    -------
    generalised : ndarray (n_dof,)
        G (lift, roll moment, pitch moment) in the vehicle's DOFs [N, N m].
    side_force : float
        Along +y [N].
    weights : tuple
        (k, fr): the wind-point pair and weight the side force is lumped with (k = -1: not
        on the deck).
    """
    f = run.fleet
    n = f.ndof[slot]
    va = run._vaero
    d = f.dsign[slot]
    xc = x - d * f.aero_cp[slot]
    crosswind = along = p_rate = 0.0
    k, fr = -1, 0.0
    if run.aero_mode != AeroMode.OFF:
        kk, fr = _wind_point_bracket(xc, va, run.wind_x.size)
        col = run.wind_column()
        turbulence = 1.0 if run.aero_mode == AeroMode.FULL else 0.0
        u = run.wind_u[:, col] * turbulence
        crosswind = run.U + u[kk] * (1 - fr) + u[kk + 1] * fr
        v = run.wind_v[:, col] * turbulence  # generated whenever vehicle aerodynamics is on
        along = v[kk] * (1 - fr) + v[kk + 1] * fr
        if qd is not None:
            pr = run.wind_shapes[1] @ qd
            p_rate = pr[kk] * (1 - fr) + pr[kk + 1] * fr
        if 0.0 <= xc <= run.deck_length:
            k = kk
    vr, psi = relative_wind(crosswind, along, p_rate, d, d * speed)
    cs, cl, cr, cp = coefficients_at(va.yaw, va.tables[f.aero_class[slot]], psi)
    lane = va.lane_windward if y < 0.0 else va.lane_leeward
    qa = 0.5 * va.rho * vr * vr * f.aero_area[slot] * lane
    h = f.aero_height[slot]
    G = run.vehicle_aero.load_shapes(run._slot_model[slot])
    loads = np.array([qa * cl, -qa * h * cr, qa * h * cp] + ([qa * cs] if G.shape[1] == 4 else []))
    return G[:n] @ loads, d * qa * cs, (k, fr)


def settle_vehicle(run, slot: int, x: float, y: float, speed: float, q, qd, aero_speed=None):
    """Static equilibrium of one vehicle on the road under its wheels, written into the pool.

    The static state solves ``K u = g + B_t k_t r``; the tyre dampers still see the road
    rate r', so the start acceleration is ``M^-1 B_t c_t r'``, not zero (a wrong start
    acceleration would cost the integrator its second order). With vehicle aerodynamics the
    loads of the relative wind at ``aero_speed`` (default ``speed``) are in the balance too.

    Returns
    -------
    fc : ndarray (wheels,)
        Tyre forces [N], compressive positive.
    phis : ndarray (wheels, modes)
        The wheels' deck shapes.
    """
    f = run.fleet
    m = run._slot_model[slot]
    n, nw = f.ndof[slot], f.nw[slot]
    r, rdot, phis = road_under(run, slot, x, y, q, qd, speed)
    if run.settings.moving_force:
        fc = f.fstat[slot, :nw].copy()
    else:
        rhs = f.g[slot, :n].copy()
        if run.vehicle_aero is not None:  # with the aerodynamic loads at its actual speed
            rhs += vehicle_aero_loads(run, slot, x, y, speed if aero_speed is None else aero_speed, qd)[0]
        np.add.at(rhs, m.wheel_dof, m.k_t * r)
        u = np.linalg.solve(m.K, rhs)
        damp = np.zeros(n)
        np.add.at(damp, m.wheel_dof, m.c_t * rdot)
        f.u[slot, :n] = u
        f.ud[slot, :n] = 0.0
        f.ua[slot, :n] = np.linalg.solve(f.M[slot, :n, :n], damp)
        fc = m.k_t * (r - u[m.wheel_dof]) + m.c_t * rdot
    f.fc_last[slot, :nw] = fc
    return fc, phis


def deck_aero_modal_forces(run, q, qd, turbulence: bool) -> np.ndarray:
    """Generalised aerodynamic forces for deck state (q, qd) at time ``run.t``.

    ``turbulence`` False: the mean wind only. In motion-only mode the still-deck forces
    are removed. With the unsteady deck model, its linear forces with the lag states at
    rest, Omega^2 q_ref + K_se (q - q_ref) + C_se q' + Q_b (its M_se q'' is
    :func:`_start_accelerations`'), the lift's and moment's part of Q_b through the
    admittance filter's start state (its stationary state on a whole record; at rest on
    its input, chi(0) = 1, otherwise), as the kernel's first step reads it. Returns Q
    [N / sqrt(kg)] per mode.
    """
    Q = np.zeros(run.model.n_modes)
    if run.aero_mode == AeroMode.OFF:
        return Q
    nw = run.wind_x.size
    tda = run.unsteady_aero
    if tda is not None:
        Q = run.model.omega**2 * run.q_ref + tda.K_se @ (q - run.q_ref) + tda.C_se @ qd
        if turbulence:
            col = run.wind_column()
            uw = np.stack([run.wind_u[:, col], run.wind_w[:, col]])
            filtered = np.einsum("cmk,ck->m", tda.G_filtered, uw)
            st = run._bridge_st
            if st.adm_started[0]:
                filtered = tda.admittance_direct * filtered + st.adm.sum(axis=0)
            Q = Q + np.einsum("cmk,ck->m", tda.G_direct, uw) + filtered
        return Q
    if turbulence and run.aero_mode == AeroMode.FULL:
        col = run.wind_column()
        u, w = run.wind_u[:, col], run.wind_w[:, col]
    else:
        u = w = np.zeros(nw)
    Wh, Wp, Wa = run.wind_shapes
    motion = (Wh @ qd, Wp @ qd, Wa @ q, Wa @ qd)
    D, L, M = run.aero.forces(run.U, u, w, *motion)
    if run.deck_traffic is not None:  # the coefficients' traffic increments (bridgesim.traffic.traffic_aero)
        for phi, side in zip(run.occupancy, run.traffic_side_aero):
            d, lift, m = side.forces(run.U, u, w, *motion)
            D, L, M = D + phi * d, L + phi * lift, M + phi * m
    if run.aero_mode == AeroMode.MOTION_ONLY:
        D, L, M = D - run.D0, L - run.L0, M - run.M0
    wt = run.wweights
    return Wh.T @ (wt * L) + Wp.T @ (wt * D) + Wa.T @ (wt * M)


def _vehicle_side_forces(run, slots, pos, qd=None) -> np.ndarray:
    """Generalised deck loads of the vehicles' side forces (lateral at road level, with the
    torque about the reference point), lumped onto the wind points as the kernel does."""
    Q = np.zeros(run.model.n_modes)
    if run.aero_mode == AeroMode.OFF:
        return Q
    _, Wp, Wa = run.wind_shapes
    e = run._vaero.road_height
    for slot in slots:
        if run.fleet.force_only[slot]:
            continue
        x, y, speed = pos[int(run.fleet.id[slot])]
        _, side, (k, fr) = vehicle_aero_loads(run, slot, x, y, speed, qd)
        if k >= 0:
            Q += side * ((1 - fr) * Wp[k] + fr * Wp[k + 1]) + e * side * ((1 - fr) * Wa[k] + fr * Wa[k + 1])
    return Q


def mean_wind_equilibrium(run, max_iter: int = 200, tol: float = 1e-13) -> np.ndarray:
    """The bare deck's static equilibrium under the mean wind alone (no turbulence, no
    vehicles, no traffic increments): the mean state the multi-rate step linearises the
    deck's motion about (``solver.deck_aero_step = "multirate"``).

    A fixed point q = Q(q) / omega^2 on the quasi-steady forces of the twisted still deck
    (the aerodynamic stiffness is a small part of the structure's, so it contracts fast).

    Returns
    -------
    ndarray
        q_ref (modes,).

    Raises
    ------
    DivergenceError
        When it does not converge (aerodynamic divergence at this mean wind).
    """
    nm = run.model.n_modes
    if run.aero_mode != AeroMode.FULL:  # motion only, or no wind: the untwisted deck
        return np.zeros(nm)
    omega2 = run.model.omega**2
    q, zero_q = np.zeros(nm), np.zeros(nm)
    for _ in range(max_iter):
        # the run's occupancy is still zero while its bundles are built: the bare deck's forces
        q_new = deck_aero_modal_forces(run, q, zero_q, turbulence=False) / omega2
        change = np.max(np.abs(q_new - q)) if nm else 0.0
        q = q_new
        if change <= tol * max(np.max(np.abs(q)), 1e-300):
            return q
    raise DivergenceError("the deck's static equilibrium under the mean wind did not converge (divergence?)")


def initialise(run, frame=None, max_iter: int = 200, tol: float = 1e-12) -> np.ndarray:
    """Bridge and vehicles in static equilibrium under mean wind and the vehicles of ``frame``.

    Fixed point: vehicle static states on the deflected deck -> tyre forces -> modal
    statics (with the aerodynamic stiffness of the mean state); the vehicles' total
    contact force equals their weight whatever the deflection, so it contracts fast.
    The start accelerations are then made consistent with the loads at ``run.t``
    (turbulence, tyre dampers), as Newmark's second order needs.

    Parameters
    ----------
    run : CoupledRun
    frame : TrafficFrame or None
        The vehicles on the deck at the start (None: none).
    max_iter : int
    tol : float
        Relative change of q at which the fixed point stops.

    Returns
    -------
    ndarray
        The static modal state q (also written to ``run.q``; ``run.qd`` = 0, ``run.qdd``
        consistent).

    Raises
    ------
    DivergenceError
        When the fixed point does not converge (aerodynamic divergence, unstable vehicles).
    """
    pos = {}
    if frame is not None:
        for i in range(len(frame.vehicle_id)):
            vid = int(frame.vehicle_id[i])
            sign = 1.0 if frame.direction[i] == 0 else -1.0
            pos[vid] = (float(frame.x[i]), float(frame.y[i]), sign * float(frame.speed[i]))
            if run.fleet.slot_of_id[vid] < 0:
                run._enter(vid, int(frame.vclass[i]), int(frame.direction[i]), int(frame.lane[i]), *pos[vid], frame.t)
    f = run.fleet  # entering may have grown the pool
    if run.deck_traffic is not None:  # the occupancy of the deck's sides at the start
        front, y = f.x0.copy(), f.y0.copy()
        for slot in np.flatnonzero(f.active):
            front[slot], y[slot], _ = pos[int(f.id[slot])]
        run.update_occupancy(front, y)
    omega2 = run.model.omega**2
    q = np.zeros(run.model.n_modes)
    zero_q = np.zeros_like(q)
    slots = np.flatnonzero(f.active)
    for _ in range(max_iter):
        Q = deck_aero_modal_forces(run, q, zero_q, turbulence=False)
        for slot in slots:
            x, y, speed = pos[int(f.id[slot])]
            fc, phis = settle_vehicle(run, slot, x, y, 0.0, q, zero_q, aero_speed=speed)
            Q -= phis.T @ fc
        if run.vehicle_aero is not None:
            Q += _vehicle_side_forces(run, slots, pos)
        q_new = Q / omega2
        change = np.max(np.abs(q_new - q)) if q.size else 0.0
        q = q_new
        if change <= tol * max(np.max(np.abs(q)), 1e-300):
            break
    else:
        raise DivergenceError("static equilibrium did not converge (aerodynamic divergence or unstable vehicles?)")
    _start_accelerations(run, q, zero_q, slots, pos)
    run._start_positions = pos  # for add_stationary_motion
    return q


def _start_accelerations(run, q, qd, slots, pos) -> None:
    """Write the start state (q, qd) and accelerations consistent with all loads at
    ``run.t``: vehicles settled on the deck at q with their speed, the bridge with
    turbulence, tyre dampers and damping (Newmark's second order needs them)."""
    f = run.fleet
    Q = deck_aero_modal_forces(run, q, qd, turbulence=True)
    for slot in slots:
        x, y, speed = pos[int(f.id[slot])]
        fc, phis = settle_vehicle(run, slot, x, y, speed, q, qd)
        Q -= phis.T @ fc
    if run.vehicle_aero is not None:  # with the deck's rate when it moves (a stationary start)
        Q += _vehicle_side_forces(run, slots, pos, qd if np.any(qd) else None)
    omega = run.model.omega
    run.q[:] = q
    run.qd[:] = qd
    qdd = Q - 2.0 * run.model.zeta * omega * qd - omega**2 * q
    if run.unsteady_aero is not None:  # the self-excited forces' mass term: (I - M_se) q'' = ...
        qdd = np.linalg.solve(np.eye(q.size) - run.unsteady_aero.M_se, qdd)
    run.qdd[:] = qdd


def add_stationary_motion(run, dq, dqd) -> None:
    """Move the bridge from its static start (:func:`initialise`, called first) by a modal
    state (dq, dqd), e.g. drawn from the stationary buffeting response
    (:func:`bridgesim.bridge.buffeting.stationary_state`): the vehicles are settled again on the
    moved deck and the start accelerations made consistent with every load."""
    slots = np.flatnonzero(run.fleet.active)
    _start_accelerations(run, run.q + np.asarray(dq), np.asarray(dqd, dtype=float), slots, run._start_positions)
