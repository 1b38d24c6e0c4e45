"""Shared fixtures and the tolerance table (one place, not scattered through tests)."""

from __future__ import annotations

import os

import numpy as np
import pytest

# Keep solver caches of the test session in a temporary folder, shared by every test.
os.environ.setdefault(
    "UVMS_PLANNER_CACHE",
    os.path.join(os.environ.get("PYTEST_TMPDIR", "/tmp"), f"uvms-planner-test-cache-{os.getuid()}"),
)

# A build that misses the cache compiles before it returns in the suite, as it did before
# background compiles (tests/problems/test_background_compile.py asks for those itself):
# an interpreted first plan of a huge grid would run past the service tests' budgets.
os.environ.setdefault("UVMS_PLANNER_COMPILE", "wait")

# With the suite on several workers (pytest-xdist), a worker compiling an NLP build runs
# one compiler process, not one per CPU: the service tests that time replies against their
# budget share the machine with it.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("UVMS_PLANNER_COMPILE_JOBS", "1")

TOL = {
    "pinocchio": 1e-8,  # rigid-body part vs Pinocchio (absolute, N / N m)
    "symmetry": 1e-10,  # M - M^T
    "inverse": 1e-9,  # forward(inverse(a)) - a
    "fd_jacobian": 1e-6,  # analytic vs central finite differences
    "energy_drift": 1e-6,  # relative kinetic energy drift over 10 s, no drag
}


@pytest.fixture(scope="session")
def paper_robot():
    import models

    return models.load_robot("paper-uvms")


@pytest.fixture(scope="session")
def odin_robot():
    import models

    return models.load_robot("odin")


@pytest.fixture(scope="session")
def paper_dyn(paper_robot):
    import models

    return models.Dynamics(paper_robot)


def random_state(robot, rng: np.random.Generator, scale: float = 1.0):
    """A random configuration (|roll|, |pitch| < 0.6 rad) and quasi-velocity, sizes (6+n,)."""
    n = robot.n_joints
    q = np.concatenate([rng.normal(size=3), rng.uniform(-0.6, 0.6, 3), rng.uniform(-1.5, 1.5, n)])
    w = scale * rng.normal(size=6 + n)
    return q, w


def at_home_depth(q_frozen, robot) -> np.ndarray:
    """Coordinates (K, 6+n) frozen with the robot's home at the surface (z = 0, the
    presets' home before they moved 5 m down), moved to its home depth: the dynamics do
    not depend on the position (buoyancy and restoring moments depend on the attitude
    only, a current is uniform), so the same plan deeper is the frozen one translated."""
    q = np.array(q_frozen, dtype=float)
    q[:, 2] += float(robot.home_q[2])
    return q
