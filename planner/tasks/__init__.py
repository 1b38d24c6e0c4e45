"""End-effector tasks: reference position trajectories in NED, as offsets from the start.

=============  ====================================================================
module         holds
=============  ====================================================================
``task``       :class:`Task`, the trajectory every planner tracks
``specs``      :func:`load_task`: a name or a spec dict -> a Task (all spec checks)
``named``      the paper's tasks (``list_tasks``, ``task_parameters``)
``user``       waypoint and sample tasks, :func:`cubic_spline_path`
``blends``     :func:`parabolic_blend_path` (the conventional method's path)
``fourier``    :class:`FourierSeries`, :func:`fourier_series`, :func:`harmonic_cutoff`
``split``      :func:`frequency_split` into vehicle and arm bands, :class:`LowPassBand`
``spectrum``   a task's acceleration bandwidth; whether a plan's grid resolves it
``warp``       :class:`TimeWarp` (start and stop at rest), :class:`TimeWarped`
``curves``     the :class:`Curve` base, :class:`PiecewisePolynomial` (scipy PPoly)
``checks``     argument checks shared by the builders
=============  ====================================================================

>>> from planner.tasks import load_task
>>> task = load_task("square")
>>> task.position([0.0, 2.5]).shape
(2, 3)
"""

from planner.tasks.blends import parabolic_blend_path
from planner.tasks.curves import Curve, PiecewisePolynomial
from planner.tasks.fourier import FourierSeries, fourier_series, harmonic_cutoff
from planner.tasks.named import list_tasks, task_parameters
from planner.tasks.specs import load_task
from planner.tasks.split import DEFAULT_CUTOFF_HZ, LowPassBand, frequency_split, gaussian_sigma
from planner.tasks.task import Task
from planner.tasks.user import cubic_spline_path
from planner.tasks.warp import TimeWarp, TimeWarped

__all__ = [
    "DEFAULT_CUTOFF_HZ",
    "Curve",
    "FourierSeries",
    "LowPassBand",
    "PiecewisePolynomial",
    "Task",
    "TimeWarp",
    "TimeWarped",
    "cubic_spline_path",
    "fourier_series",
    "frequency_split",
    "gaussian_sigma",
    "harmonic_cutoff",
    "list_tasks",
    "load_task",
    "parabolic_blend_path",
    "task_parameters",
]
