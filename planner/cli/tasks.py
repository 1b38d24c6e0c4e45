"""``uvms-plan tasks``: the named tasks, one line each."""

from __future__ import annotations

import argparse

import planner

__all__ = ["HELP", "add_arguments", "run"]

HELP = "list the named tasks"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No arguments."""


def run(args: argparse.Namespace) -> int:
    """Print each named task and its description."""
    for name, desc in planner.list_tasks().items():
        print(f"{name:<24} {desc}")
    return 0
