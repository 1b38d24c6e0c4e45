"""Where every number lives in the NLP's decision vector ``z``, constraint vector ``g``
and parameter vector ``P`` (pure index arithmetic, no CasADi).

Decision vector, stage by stage (``S = n_y + n_m`` entries per stage)::

    z = [y_0, m_0, y_1, m_1, ..., y_{N-1}, m_{N-1}, y_N]
    y_k = [q_k (n), w_k (n), a_k (n), f_k (p), r_k (3)]   node k (a = w_dot, f = F / F_scale,
                                                          r = the end-effector reference,
                                                          fixed by its bounds)
    m_k = [q_m (n), w_m (n), a_m (n)]               midpoint of interval k (Hermite-Simpson;
                                                    empty for the trapezoidal scheme)

Constraint vector, stage by stage (``R = n_node_rows + n_interval_rows`` rows per stage)::

    node k:      [ID residual (n), end-effector offset p_ee(q_k) - r_k along 13
                  directions (13), clearances (n_clear)]
    interval k:  [defect q (n), defect w (n), (HS: ID residual at the midpoint (n),
                  interpolation q_m (n), interpolation w_m (n)), (thrust rate (p))]

Parameter vector ``P = [h, c_acc (n), c_jerk (6), c_drag (n), c_effort (p), c_smooth (p),
c_vel (n), F_scale (p), inv_tau (n), env (n_env), v_c (3, builds with a current)]``: the
force and row scalings are numbers of the request (the actuator limits), so a new limit
never rebuilds, ``env`` is the environment vector of
:class:`models.environment.EnvironmentLayout` and ``v_c`` the ocean current (NED, m/s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["NLPLayout"]


@dataclass(frozen=True)
class NLPLayout:
    """Sizes and offsets of the NLP of one robot size, horizon ``N`` and scheme.

    Attributes
    ----------
    n_dof, n_act : n = 6 + joints, p = actuators.
    N : number of intervals.
    midpoints : True for Hermite-Simpson (a collocation midpoint per interval).
    rate_rows : True if the thrust-rate rows exist.
    n_clear : clearance rows per node (0 without collision checks).
    n_env : size of the environment vector in ``P``.
    current : True if ``P`` ends with the current ``v_c`` (3).
    """

    n_dof: int
    n_act: int
    N: int
    midpoints: bool
    rate_rows: bool
    n_clear: int = 0
    n_env: int = 0
    current: bool = False

    # -- sizes --------------------------------------------------------------------------
    @property
    def n_y(self) -> int:
        return 3 * self.n_dof + self.n_act + 3

    @property
    def n_m(self) -> int:
        return 3 * self.n_dof if self.midpoints else 0

    @property
    def stride(self) -> int:
        return self.n_y + self.n_m

    @property
    def n_z(self) -> int:
        return self.N * self.stride + self.n_y

    @property
    def n_node_rows(self) -> int:
        return self.n_dof + 13 + self.n_clear

    @property
    def n_interval_rows(self) -> int:
        n = 2 * self.n_dof
        if self.midpoints:
            n += 3 * self.n_dof
        if self.rate_rows:
            n += self.n_act
        return n

    @property
    def row_stride(self) -> int:
        return self.n_node_rows + self.n_interval_rows

    @property
    def n_g(self) -> int:
        return self.N * self.row_stride + self.n_node_rows

    @property
    def n_p(self) -> int:
        return 1 + 4 * self.n_dof + 6 + 3 * self.n_act + self.n_env + (3 if self.current else 0)

    # -- parameter slices ----------------------------------------------------------------
    @property
    def p_slices(self) -> dict[str, slice]:
        n, p = self.n_dof, self.n_act
        o = np.cumsum([0, 1, n, 6, n, p, p, n, p, n, self.n_env, 3 if self.current else 0])
        names = (
            "h",
            "c_acc",
            "c_jerk",
            "c_drag",
            "c_effort",
            "c_smooth",
            "c_vel",
            "F_scale",
            "inv_tau",
            "env",
            "current",
        )
        return {k: slice(int(o[i]), int(o[i + 1])) for i, k in enumerate(names)}

    # -- offsets inside a node / midpoint block ---------------------------------------
    @property
    def y_slices(self) -> dict[str, slice]:
        n, p = self.n_dof, self.n_act
        return {
            "q": slice(0, n),
            "w": slice(n, 2 * n),
            "a": slice(2 * n, 3 * n),
            "f": slice(3 * n, 3 * n + p),
            "r": slice(3 * n + p, 3 * n + p + 3),
        }

    @property
    def m_slices(self) -> dict[str, slice]:
        n = self.n_dof
        return {"q": slice(0, n), "w": slice(n, 2 * n), "a": slice(2 * n, 3 * n)}

    # -- global index arrays -----------------------------------------------------------
    def node_index(self, name: str) -> np.ndarray:
        """(N+1, size) global indices of node quantity ``name`` (q, w, a, f, r)."""
        s = self.y_slices[name]
        return self.stride * np.arange(self.N + 1)[:, None] + np.arange(s.start, s.stop)[None, :]

    def mid_index(self, name: str) -> np.ndarray:
        """(N, size) global indices of midpoint quantity ``name`` (Hermite-Simpson only)."""
        s = self.m_slices[name]
        base = self.stride * np.arange(self.N)[:, None] + self.n_y
        return base + np.arange(s.start, s.stop)[None, :]

    def node_block_index(self) -> np.ndarray:
        """(n_y, N+1): the node block's local inputs in the global ``z``."""
        return (self.stride * np.arange(self.N + 1))[None, :] + np.arange(self.n_y)[:, None]

    def interval_block_index(self) -> np.ndarray:
        """(S + n_y, N): interval ``k`` sees ``[y_k, m_k, y_k+1]`` (contiguous)."""
        return (self.stride * np.arange(self.N))[None, :] + np.arange(self.stride + self.n_y)[
            :, None
        ]

    def node_weights(self) -> np.ndarray:
        """(N+1,) quadrature weights (times ``h``) of the node terms: trapezoidal
        ``1/2, 1, ..., 1, 1/2``; Hermite-Simpson ``1/6, 1/3, ..., 1/3, 1/6`` (the midpoints
        carry ``2/3``)."""
        mid = 1.0 / 3.0 if self.midpoints else 1.0
        w = np.full(self.N + 1, mid)
        w[[0, -1]] = 0.5 * mid
        return w

    def node_row0(self) -> np.ndarray:
        return self.row_stride * np.arange(self.N + 1)

    def interval_row0(self) -> np.ndarray:
        return self.row_stride * np.arange(self.N) + self.n_node_rows

    def node_rows(self, name: str) -> np.ndarray:
        """(N+1, size) global rows of node constraint ``name`` (id, ee, clear)."""
        n = self.n_dof
        local = {
            "id": np.arange(n),
            "ee": np.arange(n, n + 13),
            "clear": np.arange(n + 13, n + 13 + self.n_clear),
        }[name]
        return self.node_row0()[:, None] + local[None, :]

    def interval_rows(self, name: str) -> np.ndarray:
        """(N, size) global rows of interval constraint ``name``.

        ``defect_q``, ``defect_w``, ``id_mid``, ``interp_q``, ``interp_w``, ``rate``.
        """
        n, p = self.n_dof, self.n_act
        names = ["defect_q", "defect_w"]
        sizes = [n, n]
        if self.midpoints:
            names += ["id_mid", "interp_q", "interp_w"]
            sizes += [n, n, n]
        if self.rate_rows:
            names.append("rate")
            sizes.append(p)
        if name not in names:
            raise KeyError(name)
        i = names.index(name)
        start = int(np.sum(sizes[:i]))
        return self.interval_row0()[:, None] + np.arange(start, start + sizes[i])[None, :]

    def row_labels(self) -> list[tuple[str, int, int]]:
        """``(constraint name, node or interval index, component)`` for every row of ``g``."""
        labels: list[tuple[str, int, int]] = [("", 0, 0)] * self.n_g
        for name in ("id", "ee", "clear"):
            rows = self.node_rows(name)
            for k in range(rows.shape[0]):
                for j, r in enumerate(rows[k]):
                    labels[int(r)] = (name, k, j)
        names = ["defect_q", "defect_w"]
        if self.midpoints:
            names += ["id_mid", "interp_q", "interp_w"]
        if self.rate_rows:
            names.append("rate")
        for name in names:
            rows = self.interval_rows(name)
            for k in range(rows.shape[0]):
                for j, r in enumerate(rows[k]):
                    labels[int(r)] = (name, k, j)
        return labels
