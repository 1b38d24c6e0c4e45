"""The hand-written reference of the NLP benchmark (``benchmarks/nlp.py``): the same
transcription written with ``casadi.Opti`` in a loop over the nodes and ``expand=True``,
what a user writes by hand (see ``nlp.py``'s docstring for what is compared)."""

from __future__ import annotations

import time

import numpy as np
from nlp_problems import SMALL, perturbed, rss_mb, solver_problem

_EVALS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")
_KEEP_PLAIN = ("print_level", "sb", "tol", "acceptable_tol", "constr_viol_tol", "max_iter")


def _ref_summary(stats: dict, wall: float) -> dict:
    ip = float(stats.get("t_wall_total", wall))
    ev = sum(float(stats.get(f"t_wall_{k}", 0.0)) for k in _EVALS)
    return {
        "time_s": ip,
        "cpu_s": float(stats.get("t_proc_total", 0.0)),
        "wall_s": wall,
        "eval_s": ev,
        "ipopt_internal_s": ip - ev,
        "iterations": stats.get("iter_count"),
        "status": stats.get("return_status"),
    }


def worker_reference(N: int, faults: str, settings: str = "tuned") -> dict:
    """The hand-written Opti + expand version of the same problem (``settings``:
    ``"tuned"`` = our IPOPT options, ``"plain"`` = IPOPT defaults + our tolerances)."""
    import casadi as ca

    import models
    from problems.trajectory import NLPSettings, ipopt_options
    from problems.trajectory.guess import ik_guess

    robot, dyn, t, q0, ee_ref, masks = solver_problem(N, faults)
    fn = dyn.functions
    n, p = robot.n_dof, robot.n_actuators
    h = float(t[1] - t[0])
    E = np.asarray(robot.allocation_matrix)
    lim = np.asarray(robot.actuator_limits)
    F_max = np.abs(lim).max(axis=1)
    tau_s = np.abs(E) @ F_max
    modal = models.modal_analysis(robot)
    om = np.r_[[modal.vehicle_frequency] * 6, [modal.arm_frequency] * 3]
    qh = np.array(robot.home_q)
    D_ref = np.array([abs(dyn.drag_vector(qh, 0.5 * np.eye(n)[i])[i]) for i in range(n)])
    c_acc, c_jerk = 1.0 / om**4, 0.01 / om[:6] ** 6
    c_drag, c_eff, c_sm = 1.0 / D_ref**2, 1.0 / F_max**2, 0.01 / F_max**2
    tol = 1e-3
    rp = np.radians(30.0)
    jl = np.asarray(robot.joint_limits)

    rss0 = rss_mb()
    t_build = time.perf_counter()
    opti = ca.Opti()
    Q, W = opti.variable(n, N + 1), opti.variable(n, N + 1)
    A, F = opti.variable(n, N + 1), opti.variable(p, N + 1)
    ref = opti.parameter(3, N + 1)
    q0p, w0p = opti.parameter(n), opti.parameter(n)
    lo, hi = opti.parameter(p, N + 1), opti.parameter(p, N + 1)
    J = 0
    opti.subject_to(Q[:, 0] == q0p)
    opti.subject_to(W[:, 0] == w0p)
    for k in range(N + 1):
        wk = 0.5 if k in (0, N) else 1.0
        tau = fn["inverse_dynamics"](Q[:, k], W[:, k], A[:, k])
        opti.subject_to((tau - ca.mtimes(E, F[:, k])) / tau_s == 0)
        if k > 0:
            p_ee = fn["ee_position"](Q[:, k])
            opti.subject_to(opti.bounded(ref[:, k] - tol, p_ee, ref[:, k] + tol))
        opti.subject_to(opti.bounded(lo[:, k], F[:, k], hi[:, k]))
        opti.subject_to(opti.bounded(-rp, Q[3:5, k], rp))
        opti.subject_to(opti.bounded(jl[:, 0], Q[6:, k], jl[:, 1]))
        D = fn["drag_vector"](Q[:, k], W[:, k])
        J += wk * h * ca.dot(c_acc, A[:, k] ** 2)
        J += wk * h * (ca.dot(c_drag, D**2) + ca.dot(c_eff, F[:, k] ** 2))
        if k < N:
            qd0 = fn["qdot"](Q[:, k], W[:, k])
            qd1 = fn["qdot"](Q[:, k + 1], W[:, k + 1])
            opti.subject_to(Q[:, k + 1] - Q[:, k] - h / 2 * (qd0 + qd1) == 0)
            opti.subject_to(W[:, k + 1] - W[:, k] - h / 2 * (A[:, k] + A[:, k + 1]) == 0)
            J += ca.dot(c_jerk, (A[:6, k + 1] - A[:6, k]) ** 2) / h
            J += ca.dot(c_sm, (F[:, k + 1] - F[:, k]) ** 2) / h
    opti.minimize(J)
    ipopt = ipopt_options(NLPSettings())  # the very same IPOPT settings as ours
    if settings == "plain":
        ipopt = {k: ipopt[k] for k in _KEEP_PLAIN}
    opti.solver("ipopt", {"expand": True, "print_time": True}, ipopt)  # for t_wall_total
    t_formulate = time.perf_counter() - t_build

    node_masks = np.ones((N + 1, p))
    node_masks[:-1] *= masks
    node_masks[1:] *= masks
    F_lo, F_hi = lim[:, 0] * node_masks, lim[:, 1] * node_masks

    def solve(q_start, w_start, reference, guess):
        opti.set_value(ref, reference.T)
        opti.set_value(q0p, q_start)
        opti.set_value(w0p, w_start)
        opti.set_value(lo, F_lo.T)
        opti.set_value(hi, F_hi.T)
        for var, val in zip((Q, W, A, F), guess):
            opti.set_initial(var, val.T)
        t0 = time.perf_counter()
        try:
            sol = opti.solve()
            stats, ok = sol.stats(), True
        except RuntimeError:
            stats, ok = opti.stats(), False
        wall = time.perf_counter() - t0
        vals = tuple(np.atleast_2d(opti.debug.value(v)).T for v in (Q, W, A, F))
        return wall, stats, ok, vals

    g0 = ik_guess(dyn, t, ee_ref, q0, np.zeros(n), node_masks, F_lo, F_hi, rp)
    wall, st, _, vals = solve(q0, np.zeros(n), ee_ref, (g0.q, g0.w, g0.a, g0.F))
    cold = _ref_summary(st, wall)
    out = {
        "settings": settings,
        "build_s": t_formulate + wall - cold["time_s"],
        "formulate_s": t_formulate,
        "cold": cold,
        "peak_rss_build_and_cold_mb": rss_mb(),
        "rss_before_build_mb": rss0,
    }
    q1, w1, ref1 = perturbed(dyn, q0, ee_ref, SMALL)
    wall, st, _, _ = solve(q1, w1, ref1, vals)
    out["warm_primal"] = _ref_summary(st, wall)
    out["peak_rss_mb"] = rss_mb()
    return out
