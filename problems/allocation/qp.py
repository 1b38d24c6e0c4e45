"""The allocation QP: actuator forces for demanded generalised forces, per time step.

Problem solved at every step (``mode="slack"``, the default)::

    min_{F, s}  1/2 F^T R F + rho/2 |s|^2
    s.t.        E F + s = tau
                lo <= F <= hi

with ``R = diag(weights)``, ``lo = max(F_min, F_prev - rate dt)``,
``hi = min(F_max, F_prev + rate dt)`` (the actuator limits win where the rate window
lies outside them) and ``lo = hi = 0`` for failed actuators. The slack ``s`` is the
unmet part of ``tau``; ``rho = slack_weight / lambda_min(E R^-1 E^T)`` makes it
negligible (relative size ``1 / slack_weight``) whenever ``tau`` is reachable, and
least-squares small when it is not.

``mode="scale"`` keeps the direction of ``tau`` when its size is out of reach::

    min  1/2 F^T R F + rho/2 |s|^2 - c a
    s.t. E F + s = a u,  lo <= F <= hi,  0 <= a <= |P tau|,  u = P tau / |P tau|

where ``P`` projects onto the range of the healthy actuators' columns (the part of
``tau`` no healthy actuator can produce is reported unmet at once),
``alpha = a / |P tau|`` is reported as ``scale``, and
``c = scale_gain * F_0^T R F_0 / |P tau| + 1e-3 min(w) |P tau|`` (``F_0`` the
unbounded weighted-pseudoinverse solution) exceeds the marginal effort cost
``dJ/da`` when no bound is active, so ``alpha = 1`` whenever ``tau`` is reachable
away from the edge of the reachable set (just inside it, ``alpha`` may stay a
little below 1).

Symbols: ``E`` = ``allocation_matrix`` (m, p), ``F`` actuator forces (p,) [N or N m],
``tau`` generalised forces (m,) [N, N m], ``R`` = ``diag(weights)``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from models._arrays import freeze as _readonly
from models.errors import InvalidRequestError, UnknownNameError
from problems.allocation.backends import Backend, QPData, RawSolution, backend_class
from problems.allocation.bounds import effective_bounds
from problems.allocation.checks import (
    check_allocation_matrix,
    check_dt,
    check_limits,
    check_mask,
    check_masks,
    check_positive,
    check_rate_limits,
    check_vector,
    check_weights,
)
from problems.allocation.closed_form import weighted_pseudoinverse
from problems.allocation.result import (
    AllocationResult,
    AllocationTrajectory,
    Step,
    trajectory_stats,
)

__all__ = ["AllocationQP", "AllocationResult", "AllocationTrajectory"]

_MODES = ("slack", "scale")
_MASK_CACHE_SIZE = 256


class AllocationQP:
    """Thrust/torque allocation as a QP, built once and warm-started step to step.

    Parameters
    ----------
    allocation_matrix
        ``E``, (m, p): ``tau = E F`` with m = 6+n generalised forces (body-frame
        force [N], moment about the body origin [N m], joint torques [N m]) and p
        actuators (thrusters in robot-file order, then joint motors).
    limits
        (p, 2) ``[F_min, F_max]`` per actuator [N or N m].
    weights
        (p,) positive diagonal of ``R`` (default all 1).
    slack_weight
        Relative slack weight (``rho = slack_weight / lambda_min(E R^-1 E^T)``): the
        relative error against the exact equality when ``tau`` is reachable is about
        ``1 / slack_weight``. Default: 1e8 (1e4 for ``"proxsuite"``, which needs
        thousands of iterations with larger values).
    mode
        ``"slack"`` (least-squares unmet part) or ``"scale"`` (scale ``tau`` down,
        direction kept, when it is out of reach).
    backend
        ``"osqp"`` (default), ``"daqp"``, ``"quadprog"``, ``"proxsuite"``,
        ``"closed-form"`` (weighted pseudoinverse then clipping; may break the
        equality), or ``"qpsolvers:<name>"`` for any solver that qpsolvers lists
        (rebuilt every step, no warm start). See :func:`available_backends`.
    eps
        Solver tolerance (OSQP ``eps_abs = eps_rel``; daqp ``primal_tol``; proxsuite
        ``eps_abs``; through qpsolvers, for the solvers whose settings are known).
    rate_limits
        Scalar or (p,) maximum ``|dF/dt|`` [N/s or N m/s]; ``None`` for none.
    dt
        Default step [s] for the rate limits (``solve(dt=...)`` overrides).
    max_iter
        Solver iteration limit.
    scale_gain
        Factor in the gain ``c`` on ``alpha`` (scale mode).
    backend_options
        Extra settings passed to the backend unchanged (e.g. OSQP's ``polishing``).

    Notes
    -----
    One instance holds one solver's warm-start state: use one per thread (or per
    simulated vehicle); it is not safe to share between threads.

    Raises
    ------
    InvalidRequestError
        Bad shapes, non-finite values, non-positive weights, ``F_min > F_max``.
    UnknownNameError
        Unknown ``backend`` or ``mode`` (the message lists the valid ones).
    SolverError
        The backend's package is not installed (the message says what to install).
    """

    def __init__(
        self,
        allocation_matrix: ArrayLike,
        limits: ArrayLike,
        *,
        weights: ArrayLike | None = None,
        slack_weight: float | None = None,
        mode: str = "slack",
        backend: str = "osqp",
        eps: float = 1e-5,
        rate_limits: ArrayLike | float | None = None,
        dt: float | None = None,
        max_iter: int = 4000,
        scale_gain: float = 10.0,
        backend_options: dict[str, Any] | None = None,
    ) -> None:
        E = check_allocation_matrix(allocation_matrix)
        p = E.shape[1]
        self._E = _readonly(E)
        lo, hi = check_limits(limits, p)
        self._lo0, self._hi0 = _readonly(lo), _readonly(hi)
        w = check_weights(weights, p)
        self._w = _readonly(w)
        backend_cls = backend_class(backend)
        if slack_weight is None:
            slack_weight = backend_cls.default_slack_weight
        for name, val in (("slack_weight", slack_weight), ("eps", eps), ("scale_gain", scale_gain)):
            check_positive(name, val)
        if int(max_iter) < 1:
            raise InvalidRequestError(f"max_iter must be >= 1, got {max_iter!r}", field="max_iter")
        if mode not in _MODES:
            raise UnknownNameError(
                f"unknown allocation mode {mode!r}; available: {list(_MODES)}", field="mode"
            )
        rate = check_rate_limits(rate_limits, p)
        self._rate = None if rate is None else _readonly(rate)
        self._dt = check_dt(dt)
        if backend_options is not None and not isinstance(backend_options, dict):
            raise InvalidRequestError("backend_options must be a dict", field="backend_options")

        # rho from the smallest non-zero eigenvalue of G = E R^-1 E^T.
        g = np.linalg.eigvalsh((E / w) @ E.T)
        g_pos = g[g > 1e-12 * max(g.max(), 1e-300)]
        if g_pos.size == 0:
            raise InvalidRequestError(
                "allocation_matrix has no authority at all (all zero)", field="allocation_matrix"
            )
        self._rho = float(slack_weight / g_pos.min())
        self._mode = mode
        self._scale_gain = float(scale_gain)
        self._data = QPData(
            E=self._E,
            weights=self._w,
            rho=self._rho,
            scale_mode=(mode == "scale"),
            eps=float(eps),
            max_iter=int(max_iter),
            options=dict(backend_options or {}),
            g_min=float(g_pos.min()),
        )
        self._backend_name = backend
        self._slack_weight = float(slack_weight)
        self._backend = backend_cls(self._data)
        self._fallback: Backend | None = None
        self._eps = float(eps)
        self._w_min = float(w.min())
        self._proj_cache: dict[bytes, tuple[NDArray, NDArray]] = {}
        self._mask_cache: dict[bytes, NDArray[np.bool_]] = {}
        self._all_healthy = _readonly(np.ones(p, dtype=bool))
        self._tol0 = _readonly(10.0 * self._eps * np.maximum(1.0, hi - lo))

    # ------------------------------------------------------------------ properties
    @property
    def allocation_matrix(self) -> NDArray[np.float64]:
        """(m, p) ``E`` (read-only)."""
        return self._E

    @property
    def limits(self) -> NDArray[np.float64]:
        """(p, 2) default ``[F_min, F_max]``."""
        return np.column_stack([self._lo0, self._hi0])

    @property
    def n_generalised(self) -> int:
        """m = 6+n."""
        return self._E.shape[0]

    @property
    def n_actuators(self) -> int:
        """p."""
        return self._E.shape[1]

    @property
    def backend(self) -> str:
        """Name of the backend in use."""
        return self._backend_name

    @property
    def mode(self) -> str:
        """``"slack"`` or ``"scale"``."""
        return self._mode

    @property
    def rho(self) -> float:
        """Absolute slack weight ``rho``."""
        return self._rho

    @property
    def slack_weight(self) -> float:
        """Relative slack weight in use."""
        return self._slack_weight

    # ------------------------------------------------------------------ helpers
    def _healthy(self, mask: ArrayLike | None) -> NDArray[np.bool_]:
        if mask is None:
            return self._all_healthy
        mk = np.asarray(mask, dtype=np.float64)
        key = mk.tobytes()
        healthy = self._mask_cache.get(key)
        if healthy is not None:
            return healthy
        check_mask(mk, mask, self.n_actuators)
        healthy = self._all_healthy if mk.all() else _readonly(mk == 1.0)
        if len(self._mask_cache) >= _MASK_CACHE_SIZE:
            self._mask_cache.clear()
        self._mask_cache[key] = healthy
        return healthy

    def _bounds(
        self,
        healthy: NDArray[np.bool_],
        F_prev: ArrayLike | None,
        dt: float | None,
        limits: ArrayLike | None,
    ) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, bool]:
        """Effective ``lo, hi``, the limits ``lo0, hi0``, the activity tolerance, and
        whether a rate window applies at this step."""
        if limits is None:
            lo0, hi0, tol = self._lo0, self._hi0, self._tol0
        else:
            lo0, hi0 = check_limits(limits, self.n_actuators)
            tol = 10.0 * self._eps * np.maximum(1.0, hi0 - lo0)
        rated = self._rate is not None and F_prev is not None
        if rated:
            step = self._dt if dt is None else check_dt(dt)
            if step is None:
                raise InvalidRequestError(
                    "rate limits need dt: pass solve(dt=...) or AllocationQP(dt=...)", field="dt"
                )
            window = (check_vector(F_prev, self.n_actuators, "F_prev"), self._rate * step)
        else:
            window = None
        failed = None if healthy is self._all_healthy else ~healthy
        lo, hi = effective_bounds(lo0, hi0, window, failed)
        return lo, hi, lo0, hi0, tol, rated

    def _projector(self, healthy: NDArray[np.bool_]) -> tuple[NDArray, NDArray]:
        """(m, m) projector onto the range of the healthy columns of ``E``, and the
        (p, m) weighted pseudoinverse with the failed rows zero."""
        key = healthy.tobytes()
        hit = self._proj_cache.get(key)
        if hit is None:
            if len(self._proj_cache) >= _MASK_CACHE_SIZE:
                self._proj_cache.clear()
            X = weighted_pseudoinverse(self._E, healthy / self._w)
            hit = (_readonly(self._E @ X), _readonly(X))
            self._proj_cache[key] = hit
        return hit

    def _fallback_solve(
        self, tau: NDArray, lo: NDArray, hi: NDArray, gain: float, a_max: float
    ) -> RawSolution:
        if self._fallback is None:
            self._fallback = backend_class("closed-form")(self._data)
        return self._fallback.solve(tau, lo, hi, gain, a_max)

    def _scale_target(
        self, tau: NDArray[np.float64], healthy: NDArray[np.bool_]
    ) -> tuple[NDArray[np.float64], float, float]:
        """Scale mode: the unit direction ``u`` of ``P tau``, the gain ``c`` on ``a`` and
        ``a_max = |P tau|`` (see the module docstring)."""
        Pm, X = self._projector(healthy)
        tau_r = Pm @ tau
        a_max = float(np.sqrt(tau_r @ tau_r))
        if a_max <= 0.0:
            return np.zeros_like(tau), 0.0, a_max
        F0 = X @ tau_r
        gain = self._scale_gain * float(F0 @ (self._w * F0)) / a_max
        gain += 1e-3 * self._w_min * a_max
        return tau_r / a_max, gain, a_max

    # ------------------------------------------------------------------ solving
    def _step(
        self,
        tau: NDArray[np.float64],
        healthy: NDArray[np.bool_],
        F_prev: ArrayLike | None,
        dt: float | None,
        limits: ArrayLike | None,
    ) -> Step:
        lo, hi, lo0, hi0, tol, rated = self._bounds(healthy, F_prev, dt, limits)
        if self._mode == "scale":
            tau_in, gain, a_max = self._scale_target(tau, healthy)
        else:
            tau_in, gain, a_max = tau, 0.0, 0.0
        raw = self._backend.solve(tau_in, lo, hi, gain, a_max)
        status, message = raw.status, raw.message
        if raw.F is None:
            raw = self._fallback_solve(tau_in, lo, hi, gain, a_max)
            status, message = "failed", f"{message}; used clipped closed form"
        x = raw.F
        F = np.minimum(np.maximum(x, lo), hi)
        clipped = max(float(np.abs(F - x).max()), raw.violation)
        tau_ach = self._E @ F
        unmet = tau - tau_ach
        active = ((F - lo) <= tol) | ((hi - F) <= tol)
        if healthy is not self._all_healthy:
            active &= healthy
        if rated:
            at_limit = ((F - lo0) <= tol) | ((hi0 - F) <= tol)
            saturated = bool((at_limit & healthy).any())
        else:
            saturated = bool(active.any())
        if self._mode == "scale":
            alpha = min(max(raw.a / a_max, 0.0), 1.0) if a_max > 0.0 else 1.0
        else:
            alpha = 1.0
        return Step(
            F, tau_ach, unmet, status, raw.iterations, active, saturated, clipped, alpha, message
        )

    def solve(
        self,
        tau: ArrayLike,
        mask: ArrayLike | None = None,
        F_prev: ArrayLike | None = None,
        dt: float | None = None,
        limits: ArrayLike | None = None,
    ) -> AllocationResult:
        """Allocate one step.

        Parameters
        ----------
        tau
            (m,) demanded generalised forces [N, N m].
        mask
            (p,) 0/1 health mask (1 = healthy); failed actuators get exactly 0.
        F_prev
            (p,) previous actuator forces, for the rate limits (ignored without
            ``rate_limits``; no rate limit at this step when ``None``).
        dt
            Step [s] for the rate limits (default: the constructor's ``dt``).
        limits
            (p, 2) actuator limits for this step only (default: the constructor's).

        Returns
        -------
        AllocationResult
            Never outside the bounds; ``E F + unmet = tau`` exactly.
        """
        t0 = time.perf_counter()
        tau = check_vector(tau, self.n_generalised, "tau")
        step = self._step(tau, self._healthy(mask), F_prev, dt, limits)
        return AllocationResult(
            F=_readonly(step.F),
            tau_achieved=_readonly(step.tau_achieved),
            unmet=_readonly(step.unmet),
            status=step.status,
            iterations=int(step.iterations),
            solve_time=time.perf_counter() - t0,
            active_bounds=_readonly(step.active.nonzero()[0]),
            saturated=step.saturated,
            clipped=step.clipped,
            scale=step.scale,
            backend=self._backend_name,
            message=step.message,
        )

    def solve_trajectory(
        self,
        tau_seq: ArrayLike,
        masks: ArrayLike | None = None,
        *,
        dt: float | None = None,
        F0: ArrayLike | None = None,
        limits: ArrayLike | None = None,
    ) -> AllocationTrajectory:
        """Allocate a whole sequence, warm-starting each step from the previous one.

        Parameters
        ----------
        tau_seq
            (N, m) demanded generalised forces, time along axis 0.
        masks
            (N, p) or (p,) 0/1 health masks, or ``None`` (all healthy).
        dt
            Step [s] for the rate limits (default: the constructor's ``dt``).
        F0
            (p,) forces before the first step (rate limit of step 0); ``None`` for
            no rate limit at step 0.
        limits
            (p, 2) limits for all steps (default: the constructor's).

        Returns
        -------
        AllocationTrajectory
            Arrays per step and ``stats`` (median/max time per step [us], counts).
        """
        m, p = self._E.shape
        T = np.asarray(tau_seq, dtype=np.float64)
        if T.ndim != 2 or T.shape[1] != m or not np.isfinite(T).all():
            raise InvalidRequestError(
                f"tau_seq must be a finite (N, {m}) array, got shape {T.shape}", field="tau_seq"
            )
        N = T.shape[0]
        H = check_masks(masks, N, p)
        if limits is not None:
            lo, hi = check_limits(limits, p)
            limits = np.column_stack([lo, hi])
        F_out = np.empty((N, p))
        unmet = np.empty((N, m))
        ach = np.empty((N, m))
        its = np.empty(N, dtype=np.int64)
        times = np.empty(N)
        scale = np.empty(N)
        clip = np.empty(N)
        sat = np.empty(N, dtype=bool)
        status: list[str] = []
        F_prev = None if F0 is None else check_vector(F0, p, "F0")
        last_key = None
        healthy = self._all_healthy
        for k in range(N):
            t0 = time.perf_counter()
            if H is not None:
                key = H[k].tobytes()
                if key != last_key:
                    healthy = self._all_healthy if H[k].all() else H[k].copy()
                    last_key = key
            st = self._step(T[k], healthy, F_prev, dt, limits)
            times[k] = time.perf_counter() - t0
            F_out[k], ach[k], unmet[k] = st.F, st.tau_achieved, st.unmet
            its[k], scale[k], clip[k], sat[k] = st.iterations, st.scale, st.clipped, st.saturated
            status.append(st.status)
            F_prev = st.F
        return AllocationTrajectory(
            F=_readonly(F_out),
            unmet=_readonly(unmet),
            tau_achieved=_readonly(ach),
            status=tuple(status),
            iterations=_readonly(its),
            solve_time=_readonly(times),
            scale=_readonly(scale),
            clipped=_readonly(clip),
            saturated=_readonly(sat),
            backend=self._backend_name,
            stats=trajectory_stats(times, status, unmet, clip, its),
        )

    def reset(self) -> None:
        """Forget the warm start (the next solve starts cold)."""
        self._backend.reset()

    def __repr__(self) -> str:
        m, p = self._E.shape
        return (
            f"AllocationQP(m={m}, p={p}, backend={self._backend_name!r}, mode={self._mode!r}, "
            f"rho={self._rho:.3g}, rate_limits={'yes' if self._rate is not None else 'no'})"
        )
