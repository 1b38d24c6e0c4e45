"""The options of each planning method (the request's ``options`` object).

Every method declares its options here; ``planner.plan(..., options={...})``, the wire
and batch manifests validate them with the method's model (unknown keys are errors,
field paths ``options.<key>``). Units SI.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field, PlainValidator, WithJsonSchema

from models.declared import HERE, DeclaredRoot, Float, Int, custom_error, fmt
from planner.requests.common import MAX_VECTOR
from problems.trajectory.options import NLPOptions, NLPSettings

__all__ = [
    "ClosedFormOptions",
    "NLPMethodOptions",
    "PseudoinverseOptions",
    "UDMPClosedFormOptions",
]

#: Largest gain [1/s^2, 1/s, ...] (exclusive).
MAX_GAIN = 1e4
Gain = Annotated[Float, Field(ge=0.0, lt=MAX_GAIN, description=f"[0, {MAX_GAIN:g})")]
#: Thrust-rate limits [N/s].
MIN_RATE_LIMIT, MAX_RATE_LIMIT = 1e-3, 1e9


class ClosedFormOptions(DeclaredRoot):
    """Options of the closed-form planners (SI units).

    Attributes
    ----------
    case : {1, 2}
        UDMP Case I (partial decomposition) or Case II (total).
    r1 : int
        Highest harmonic of the low band (paper: 1).
    cutoff_hz : float or None
        Low-band cutoff [Hz] for non-periodic tasks (zero-phase low-pass split); default
        a third of the vehicle's natural frequency from the modal analysis.
    kp, kd : float
        Task-space feedback gains [1/s^2, 1/s] of the closed-loop IK.
    k_null : float
        Null-space velocity damping [1/s].
    k_posture : float
        Null-space pull of the arm joints towards their start angles [1/s^2] (keeps the
        arm away from singular, stretched poses).
    damping : float
        Damping ``lambda`` of the damped least-squares pseudoinverses [same units as the
        Jacobian's singular values, m/rad]: bounds joint rates near singular poses.
    drag_gain : float
        ``kappa`` of eq. (42) (on the normalised drag potential); 0 disables it.
    drag_scale : float
        ``W_D = I / drag_scale^2`` [N], in [1e-3, 1e6]: normalises ``p = D^T W_D D``.
    substeps : int
        Integration steps per grid interval.
    route_residual : bool
        Route what a level cannot produce to the next level.
    blend_time : float
        Parabolic blend time [s] of the conventional (pseudoinverse) path.
    saturation_weights : bool
        Use the saturation weights of eqs. (33)-(35) in the feedforward allocation.
    lock_roll_pitch : bool
        UDMP only: give vehicle roll and pitch no share of the task (``W^-1 = 0``); the
        restoring moments hold them level, and a 2 m arm turns small rolls into large
        end-effector motion, so the weighted pseudoinverse would otherwise roll the hull.
    task_tolerance : float
        How far [m] the end-effector may be from the task, in ``(0, 10]`` (default 0.05):
        a plan further from it (after the time a start off the task needs to take it up,
        :func:`planner.methods.catch_up.task_window`) has status ``"violations"`` with a
        ``"task"`` entry. The closed forms track the task through feedback gains and do
        not bound their error (low gains or a large ``damping`` leave the arm behind).
    """

    where: ClassVar[str] = "options"

    case: Literal[1, 2] = 1
    r1: Annotated[Int, Field(ge=0, le=200)] = 1
    cutoff_hz: (
        Annotated[Float, Field(ge=1e-4, lt=100.0, description="[Hz], [0.0001, 100)")] | None
    ) = None
    kp: Gain = 25.0
    kd: Gain = 10.0
    k_null: Gain = 2.0
    k_posture: Gain = 1.0
    damping: Gain = 0.1
    drag_gain: Gain = 0.0
    drag_scale: Annotated[Float, Field(ge=1e-3, le=1e6, description="[N], [0.001, 1e6]")] = 1000.0
    substeps: Annotated[Int, Field(ge=1, le=100)] = 4
    route_residual: bool = True
    blend_time: Annotated[Float, Field(ge=1e-3, lt=100.0, description="[s], [0.001, 100)")] = 0.5
    saturation_weights: bool = True
    lock_roll_pitch: bool = True
    task_tolerance: Annotated[Float, Field(gt=0.0, le=10.0, description="[m], (0, 10]")] = 0.05


class PseudoinverseOptions(ClosedFormOptions):
    """Options of ``pseudoinverse`` (no posture pull by default).

    Attributes
    ----------
    timing : {"task", "waypoints"}
        The conventional path of a periodic task through its corners. ``"task"``
        (default): on the task's clock (the raw path's corners, the same time per side,
        the same start and stop as the task, blends of ``blend_time`` at the interior
        corners: :meth:`planner.tasks.Task.with_corner_blends`), so that the baseline and
        UDMP differ in the method, not the schedule. ``"waypoints"``: from rest to rest
        through the corners with their first at the start, blends at both ends
        (:meth:`planner.tasks.Task.with_parabolic_blends`; the behaviour before issue 13,
        kept for the frozen reference plans).
    """

    k_posture: Gain = 0.0
    timing: Literal["task", "waypoints"] = "task"


#: Range of the subsystems' natural frequencies given as data [Hz].
_FREQ = Annotated[Float, Field(ge=1e-3, le=100.0, description="[Hz], [0.001, 100]")]


class UDMPClosedFormOptions(ClosedFormOptions):
    """Options of ``udmp-closed-form`` (null-space drag gradient on by default).

    Attributes
    ----------
    weights : {"bandwidth", "damping-ratio"}
        The weights ``h_i = f(zeta_i)`` (:mod:`models.modal`). ``"bandwidth"`` (default):
        the bandwidth ratio of the subsystems restricts the slow vehicle relative to the
        arm, the damping ratio shares the motion inside each. ``"damping-ratio"``:
        ``zeta_i / min zeta`` over all coordinates (the weights before issue 13, kept for
        the frozen reference plans; they move the vehicle more than joint 1).
    vehicle_frequency_hz, arm_frequency_hz : float or None
        The subsystems' natural frequencies as data [Hz] (the paper's: 0.15 and 1.5), used
        by the weights' bandwidth ratio and, for the vehicle, the default ``cutoff_hz``;
        None: the modal analysis' own.
    k_posture : float
        As for the closed forms, default 2 [1/s^2] here: with the vehicle restricted the
        arm takes more of the motion and, pulled back with 1/s^2, stretched into singular
        poses on the ramped square (smallest singular value of its x-z Jacobian 0.04;
        0.19 with 2/s^2, plan peak thrust 18.9 -> 6.1 x limit).
    """

    drag_gain: Gain = 2.0
    k_posture: Gain = 2.0
    weights: Literal["bandwidth", "damping-ratio"] = "bandwidth"
    vehicle_frequency_hz: _FREQ | None = None
    arm_frequency_hz: _FREQ | None = None


def _rates(value: Any) -> Any:
    values = value if isinstance(value, list | tuple) else [value]
    if len(values) > MAX_VECTOR:
        raise custom_error(f"{HERE} has {len(values)} entries; at most {MAX_VECTOR} allowed")
    for x in values:
        number = isinstance(x, int | float) and not isinstance(x, bool)
        if not number or not MIN_RATE_LIMIT <= x <= MAX_RATE_LIMIT:
            raise custom_error(
                f"{HERE}: must be in [{fmt(MIN_RATE_LIMIT)}, {fmt(MAX_RATE_LIMIT)}] N/s, a "
                f"number or one per actuator, got {fmt(x)}"
            )
    return [float(x) for x in value] if isinstance(value, list | tuple) else float(value)


_RATE_SCHEMA = {"type": "number", "minimum": MIN_RATE_LIMIT, "maximum": MAX_RATE_LIMIT}


class NLPMethodOptions(NLPSettings):
    """Options of ``udmp-nlp``: the solver's settings (:class:`problems.NLPSettings`:
    ``ee_tolerance`` [m], ``roll_pitch_limit`` [rad], ``terminal_rest``, ``weights``,
    ``max_iter``, ``tol``, ...; never rebuild) and these.

    Attributes
    ----------
    intervals
        ``N``: the NLP grid, the plan's grid. Default: the intervals that resolve the
        task (5 nodes per period of its acceleration bandwidth,
        :mod:`planner.tasks.spectrum`), at least 100 and at most 200, never more than
        ``ceil(duration / task.dt)`` (:func:`planner.methods.udmp_nlp.default_intervals`;
        ``stats["grid"]`` says how the grid samples the task).
    initial_guess
        ``"auto"`` (default: ``"udmp-closed-form"`` on a grid with at least 2 nodes per
        period of the task's acceleration bandwidth, else ``"ik"``),
        ``"udmp-closed-form"`` or ``"pseudoinverse"`` (that closed-form plan on the same
        grid, its kinematics as a primal start: the thrust at the centre of its bounds, a
        monotone barrier from ``mu_init`` 2e-3, where not set; the kinematic guess when
        the closed form fails), or ``"ik"`` (the NLP's own kinematic guess, IPOPT's
        adaptive barrier). Measured in :mod:`planner.methods._nlp_start`.
    rate_limits
        Thrust-rate limits: one number [N/s] for every actuator or a list of ``p``, each in
        ``[1e-3, 1e9]`` N/s.
    build
        Build-time options (:class:`problems.NLPOptions`: ``integrator``, ``jit``,
        ``solver``, ...); a change rebuilds (cached on disk by content hash).
    catch_up_window
        ``T_c`` [s], in ``[0, 30]`` (default 1 s). When the robot does not start on the
        task (it is at rest while the task starts moving, or off the reference), the
        end-effector ball is relaxed at the nodes ``t < T_c`` to
        ``ee_tolerance + (e_0 + v_0 T_c) (1 - t / T_c)^2`` (``e_0`` the start position
        error [m], ``v_0`` the start velocity mismatch [m/s]) and is the plain
        ``ee_tolerance`` from ``T_c`` on; ``stats["catch_up"]`` says so. ``T_c`` is
        lengthened to the time the vehicle alone needs to catch up at its largest
        acceleration (:func:`planner.methods.catch_up.catch_up_time`; 3.2 s for
        ``paper-uvms`` on the unramped square) when that is longer. ``0``: no relaxation
        (a velocity mismatch over 0.05 m/s is then refused up front).
    """

    where: ClassVar[str] = "options"

    intervals: Annotated[Int, Field(ge=4, le=2000)] | None = None
    initial_guess: Literal["auto", "ik", "udmp-closed-form", "pseudoinverse"] = "auto"
    rate_limits: (
        Annotated[
            Any,
            PlainValidator(_rates),
            WithJsonSchema(
                {
                    "oneOf": [
                        _RATE_SCHEMA,
                        {"type": "array", "items": _RATE_SCHEMA, "maxItems": MAX_VECTOR},
                    ],
                    "description": "Thrust-rate limits [N/s], one or one per actuator.",
                }
            ),
        ]
        | None
    ) = None
    build: NLPOptions | None = None
    catch_up_window: Annotated[Float, Field(ge=0.0, le=30.0, description="[s], [0, 30]")] = 1.0

    def given(self) -> dict[str, Any]:
        """The options the request set (JSON-able), for the plan's record."""
        return self.model_dump(exclude_unset=True, mode="json")
