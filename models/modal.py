"""Modal analysis of the linearised UVMS (paper section 3.2): frequencies, damping ratios.

Steps (after the paper's list): (1) linearise about a configuration ``q0`` at rest,
(2) solve the undamped generalised eigenproblem ``K p = omega^2 M p``, (3)-(6) form the
mass-normalised modal matrix ``P`` (``P^T M P = I``, ``P^T K P = diag(omega^2)``),
(7) keep the diagonal of ``P^T D P`` (proportional, Rayleigh-type damping), (8) read the
decoupled modes: ``zeta_j = c_j / (2 omega_j)``.

Stiffness. A floating vehicle has no stiffness in surge, sway, heave and yaw (and
nearly none in a neutrally buoyant arm): the undamped eigenproblem would give zero
frequencies there. We add to every coordinate the *servo stiffness* its actuators can
apply at a reference amplitude ``A_ref``: ``k_i = F_i,max / A_ref`` where ``F_i,max`` is the
largest generalised force the healthy actuators produce along coordinate ``i``. It is
the stiffness of a controller that saturates at ``A_ref``; for ``paper-uvms`` with
``A_ref = 1`` it gives a vehicle surge frequency near 0.1 Hz, the order of the paper's
0.15 Hz. Restoring stiffness ``dG/dq`` (roll/pitch from the metacentric height) adds on.

Damping. Quadratic drag has zero slope at rest, so drag is linearised about a
reference speed ``U`` (default 0.5 m/s, and ``U / 1 m`` rad/s for rotations):
``D = d(D(q,w) w)/dw`` at ``w_ref``.

Weights (``h_i = f(zeta_i)``, paper section 3.1; a larger ``h_i`` moves coordinate ``i``
less in the weighted pseudoinverse). ``zeta_i`` is the damping ratio of the mode in which
coordinate ``i`` moves most. The paper's stated aim is that the weights *restrict the
heavy, slow subsystem* (the vehicle) relative to the light, fast one (the arm), and it
gives the subsystems' natural frequencies as data (section 3.3: vehicle 0.15 Hz, arm 10
times faster). So::

    h_i = (omega_fast / omega_s(i)) * zeta_i / gmean_{k in s(i)} zeta_k

with ``s(i)`` the subsystem coordinate ``i`` belongs to (the six vehicle coordinates, the
joints), ``omega_s`` its natural frequency (given, or the geometric mean of its modes'
frequencies) and ``omega_fast`` the fastest subsystem's: the bandwidth ratio scales a
subsystem as a whole, and inside it motion is allocated in inverse ratio to the damping
ratio. For ``paper-uvms`` with the paper's frequencies the translations and yaw weigh
8.2-61 and the joints 0.45-1.5 (roll 1.3, locked out of the task by default), and the low
band moves the vehicle 35 % of an end-effector motion along x (Moore-Penrose: 81 %). The
former weights ``zeta_i / min_k
zeta_k`` over all coordinates (``damping_weights``) gave joint 1 (11.97) more weight than
surge (6.36), so the low band moved the vehicle more than the arm, against the paper's aim.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.errors import InvalidRequestError
from models.robot import Robot

__all__ = ["ModalAnalysis", "modal_analysis"]


@dataclass(frozen=True)
class ModalAnalysis:
    """Result of :func:`modal_analysis` (all frequencies in rad/s).

    Attributes
    ----------
    frequencies : (6+n,) natural frequencies ``omega_j`` [rad/s], ascending.
    damping_ratios : (6+n,) ``zeta_j``.
    mode_shapes : (6+n, 6+n) mass-normalised modal matrix ``P`` (columns).
    subsystem : tuple of "vehicle" / "arm" per mode (by kinetic-energy share).
    coordinate_frequency, coordinate_damping_ratio : (6+n,) per coordinate ``i``.
    vehicle_frequency, arm_frequency : geometric means over the subsystem's modes.
    vehicle_damping_ratio, arm_damping_ratio : means over the subsystem's modes.
    weights : (6+n,) ``h_i = f(zeta_i)`` for the weighted pseudoinverse (module docstring).
    q0 : the configuration linearised about.
    damping_weights : (6+n,) the former weights ``zeta_i / min_k zeta_k`` (no bandwidth;
        derived from ``coordinate_damping_ratio``).
    weight_frequencies_hz : (vehicle, arm) natural frequencies the weights used [Hz].
    """

    frequencies: np.ndarray
    damping_ratios: np.ndarray
    mode_shapes: np.ndarray
    subsystem: tuple[str, ...]
    coordinate_frequency: np.ndarray
    coordinate_damping_ratio: np.ndarray
    vehicle_frequency: float
    arm_frequency: float
    vehicle_damping_ratio: float
    arm_damping_ratio: float
    weights: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    mass: np.ndarray
    q0: np.ndarray
    weight_frequencies_hz: tuple[float, float]

    @property
    def damping_weights(self) -> np.ndarray:
        """(6+n,) the former weights ``zeta_i / min_k zeta_k`` (no bandwidth)."""
        return self.coordinate_damping_ratio / np.min(self.coordinate_damping_ratio)

    def weights_for(self, basis: str) -> np.ndarray:
        """The weights of ``basis``: ``"bandwidth"`` (:attr:`weights`) or
        ``"damping-ratio"`` (:attr:`damping_weights`)."""
        return self.weights if basis == "bandwidth" else self.damping_weights

    @property
    def vehicle_frequency_hz(self) -> float:
        return self.vehicle_frequency / (2 * np.pi)

    @property
    def arm_frequency_hz(self) -> float:
        return self.arm_frequency / (2 * np.pi)

    def summary(self) -> dict:
        """JSON-able summary."""
        return {
            "vehicle_frequency_hz": self.vehicle_frequency_hz,
            "arm_frequency_hz": self.arm_frequency_hz,
            "vehicle_damping_ratio": self.vehicle_damping_ratio,
            "arm_damping_ratio": self.arm_damping_ratio,
            "frequencies_hz": (self.frequencies / (2 * np.pi)).tolist(),
            "damping_ratios": self.damping_ratios.tolist(),
            "subsystem": list(self.subsystem),
            "weights": self.weights.tolist(),
            "weight_frequencies_hz": list(self.weight_frequencies_hz),
        }


def _authority(robot: Robot, mask: np.ndarray | None) -> np.ndarray:
    """Largest generalised force along each coordinate with the healthy actuators."""
    E = robot.allocation_matrix
    lim = np.max(np.abs(robot.actuator_limits), axis=1)
    if mask is not None:
        lim = lim * np.asarray(mask, dtype=float)
    return np.abs(E) @ lim


def modal_analysis(
    robot: Robot,
    q0: np.ndarray | None = None,
    *,
    reference_speed: float = 0.5,
    reference_amplitude: float = 1.0,
    mask: np.ndarray | None = None,
    dynamics: Dynamics | None = None,
    vehicle_frequency_hz: float | None = None,
    arm_frequency_hz: float | None = None,
) -> ModalAnalysis:
    """Linearise about ``q0`` (default ``robot.home_q``) and decouple into modes.

    Parameters
    ----------
    reference_speed
        ``U`` [m/s] about which quadratic drag is linearised.
    reference_amplitude
        ``A_ref`` [m or rad] of the servo stiffness ``F_max / A_ref``.
    mask
        Actuator health mask (failed actuators give no servo stiffness).
    vehicle_frequency_hz, arm_frequency_hz
        The subsystems' natural frequencies [Hz] for the weights' bandwidth ratio, as data
        (the paper's: 0.15 and 1.5); None: the analysis' own (geometric means of the
        subsystems' modes). The modes themselves are not changed.
    """
    dyn = dynamics or Dynamics(robot)
    nd = robot.n_dof
    q0 = np.array(robot.home_q if q0 is None else q0, dtype=float)
    M = dyn.mass_matrix(q0)
    qs = ca.SX.sym("q", nd)
    ws = ca.SX.sym("w", nd)
    G_fn = dyn.functions["restoring"]
    K_rest = np.asarray(ca.Function("dG", [qs], [ca.jacobian(G_fn(qs), qs)])(q0))
    K_rest = K_rest @ dyn.velocity_transform(q0)
    K = 0.5 * (K_rest + K_rest.T) + np.diag(_authority(robot, mask) / reference_amplitude)
    D_fn = dyn.functions["drag_vector"]
    w_ref = np.full(nd, reference_speed)
    D = np.asarray(ca.Function("dD", [qs, ws], [ca.jacobian(D_fn(qs, ws), ws)])(q0, w_ref))
    D = 0.5 * (D + D.T)

    L = np.linalg.cholesky(M)
    Linv = np.linalg.inv(L)
    lam, V = np.linalg.eigh(Linv @ K @ Linv.T)
    lam = np.clip(lam, 0.0, None)
    P = Linv.T @ V  # P^T M P = I
    omega = np.sqrt(lam)
    c = np.diag(P.T @ D @ P)
    zeta = c / (2.0 * np.maximum(omega, 1e-12))

    energy = P * (M @ P)  # kinetic-energy share of each coordinate in each mode
    share_vehicle = energy[:6].sum(axis=0) / energy.sum(axis=0)
    subsystem = tuple("vehicle" if s >= 0.5 else "arm" for s in share_vehicle)
    part = np.abs(energy)
    dominant = np.argmax(part, axis=1)
    coord_omega = omega[dominant]
    coord_zeta = zeta[dominant]

    veh = np.array([s == "vehicle" for s in subsystem])
    vehicle_frequency = _gmean(omega[veh])
    arm_frequency = _gmean(omega[~veh]) if robot.n_joints else float("nan")
    freq_hz = (
        vehicle_frequency / (2 * np.pi) if vehicle_frequency_hz is None else vehicle_frequency_hz,
        arm_frequency / (2 * np.pi) if arm_frequency_hz is None else arm_frequency_hz,
    )
    weights = _bandwidth_weights(coord_zeta, robot.n_joints, freq_hz)
    return ModalAnalysis(
        frequencies=omega,
        damping_ratios=zeta,
        mode_shapes=P,
        subsystem=subsystem,
        coordinate_frequency=coord_omega,
        coordinate_damping_ratio=coord_zeta,
        vehicle_frequency=vehicle_frequency,
        arm_frequency=arm_frequency,
        vehicle_damping_ratio=float(np.mean(zeta[veh])),
        arm_damping_ratio=float(np.mean(zeta[~veh])) if robot.n_joints else float("nan"),
        weights=weights,
        stiffness=K,
        damping=D,
        mass=M,
        q0=q0,
        weight_frequencies_hz=freq_hz,
    )


def _gmean(x: np.ndarray) -> float:
    """Geometric mean (of positive numbers; NaN for none)."""
    return float(np.exp(np.mean(np.log(np.maximum(x, 1e-12))))) if len(x) else float("nan")


def _bandwidth_weights(
    zeta: np.ndarray, n_joints: int, frequencies_hz: tuple[float, float]
) -> np.ndarray:
    """``h_i = (omega_fast / omega_s(i)) zeta_i / gmean_{k in s(i)} zeta_k`` (module docstring);
    ``zeta`` (6+n,) per coordinate, ``frequencies_hz`` (vehicle, arm) [Hz]."""
    groups = [np.arange(6), np.arange(6, 6 + n_joints)] if n_joints else [np.arange(6)]
    freq = np.asarray(frequencies_hz[: len(groups)], dtype=float)
    if not np.all(np.isfinite(freq) & (freq > 0)):
        raise InvalidRequestError(
            f"modal: subsystem natural frequencies must be finite and > 0 Hz, got {freq.tolist()}",
            field="modal.frequencies_hz",
        )
    h = np.empty_like(zeta)
    for group, f in zip(groups, freq):
        h[group] = (freq.max() / f) * zeta[group] / _gmean(zeta[group])
    return h
