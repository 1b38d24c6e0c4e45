"""``uvms-plan simulate``: fly a saved plan in closed loop and print the rollout metrics."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import models
from models import json_codec
from models.errors import InvalidRequestError, UVMSPlannerError
from planner.cli._args import add_current_argument, parse_current
from planner.plan_result import Plan
from planner.simulation import CONTROLLERS, NOISE_PRESETS, THRUSTER_MODELS, simulate

__all__ = ["HELP", "add_arguments", "run"]

HELP = "simulate a plan in closed loop"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The plan file, the robot, sensor noise, model error, thrusters, steps, faults,
    controller and the output file."""
    parser.add_argument("plan", help="plan file (.npz, written by `uvms-plan plan`)")
    parser.add_argument("--robot", help="robot preset or file (default: the plan's robot)")
    parser.add_argument(
        "--noise",
        default=None,
        help="a preset (paper = paper-7.3, paper-4.3, paper-6.2) or JSON {channel: [mean, std]} "
        "(default: none)",
    )
    parser.add_argument("--model-error", type=float, default=0.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--thrusters", default="healey", choices=list(THRUSTER_MODELS))
    parser.add_argument("--dt", type=float, default=0.002, help="plant step [s]")
    parser.add_argument("--control-dt", type=float, default=0.01, help="control period [s]")
    parser.add_argument(
        "--faults", default=None, help="JSON [[actuator, time], ...] (default: the plan's faults)"
    )
    parser.add_argument(
        "--controller",
        default="computed-torque",
        choices=list(CONTROLLERS),
        help="closed-loop controller (default: computed-torque; 'saturation' is the "
        "paper's dynamic-state-feedback law, eqs. 30-37)",
    )
    add_current_argument(parser, "the true ocean current, NED [m/s] (default: the plan's)")
    parser.add_argument(
        "--current-error", default=None, help='JSON {"speed": m/s, "direction_deg": deg}'
    )
    parser.add_argument(
        "--current-disturbance",
        default=None,
        help='JSON {"std": m/s, "time_constant": s} (Gauss-Markov; default 0.05, 60)',
    )
    parser.add_argument("--out", default=None, help="write the metrics as JSON to this file")


def run(args: argparse.Namespace) -> int:
    """Print the rollout's settings and metrics as JSON; 0 ok, 2 bad input."""
    try:
        plan = Plan.load(args.plan)
        robot = models.load_robot(args.robot or plan.robot_name)
        noise = args.noise
        if noise and noise not in NOISE_PRESETS:
            try:
                noise = json.loads(noise)
            except json.JSONDecodeError as e:
                raise InvalidRequestError(
                    f"--noise: not a preset ({', '.join(NOISE_PRESETS)}) nor JSON: {e}",
                    field="noise",
                ) from None
        faults = json.loads(args.faults) if args.faults else None
        ro = simulate(
            robot,
            plan,
            faults=faults,
            noise=noise,
            model_error=args.model_error,
            seed=args.seed,
            thrusters=args.thrusters,
            controller=args.controller,
            dt=args.dt,
            control_dt=args.control_dt,
            current=parse_current(args.current),
            current_error=json.loads(args.current_error) if args.current_error else None,
            current_disturbance=(
                json.loads(args.current_disturbance) if args.current_disturbance else None
            ),
        )
    except (UVMSPlannerError, json.JSONDecodeError) as e:
        print(f"simulate: error: {e}", file=sys.stderr)
        return 2
    doc = json_codec.dumps({"settings": ro.settings, "metrics": ro.metrics}, indent=1)
    if args.out:
        Path(args.out).write_text(doc)
    print(doc)
    return 0
