"""``uvms-plan tasks``: the named tasks and the planning methods, one line each."""

from __future__ import annotations

import argparse

import planner

__all__ = ["HELP", "add_arguments", "run"]

HELP = "list the named tasks and the planning methods"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No arguments."""


def run(args: argparse.Namespace) -> int:
    """Print each named task and each registered method with its description."""
    for name, desc in planner.list_tasks().items():
        print(f"{name:<24} {desc}")
    print("\nmethods (--method):")
    for name, desc in planner.METHODS.items():
        print(f"{name:<24} {desc}")
    return 0
