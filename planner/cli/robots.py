"""``uvms-plan robots``: the preset robots, one line each."""

from __future__ import annotations

import argparse

import models

__all__ = ["HELP", "add_arguments", "run"]

HELP = "list the preset robots"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No arguments."""


def run(args: argparse.Namespace) -> int:
    """Print name, degrees of freedom, actuators and description of each preset."""
    for name in models.list_robots():
        r = models.load_robot(name)
        print(
            f"{name:<12} {r.n_dof} dof, {r.n_thrusters} thrusters + {r.n_joints} joints  "
            f"{r.description}"
        )
    return 0
