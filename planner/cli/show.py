"""``uvms-plan show``: draw a saved plan's UVMS in 3D, at chosen instants (a grid of views
in one PNG/PDF/SVG) or moving (``.gif``; ``.mp4`` when ffmpeg is on PATH)."""

from __future__ import annotations

import argparse
from pathlib import Path

import models
from models.errors import InvalidRequestError
from planner.drawing import ANIMATION_FORMATS, STILL_FORMATS, animate_plan, draw_instants
from planner.plan_result import Plan

__all__ = ["HELP", "add_arguments", "run"]

HELP = "draw a plan's robot in 3D at chosen times, or as an animation (.gif/.mp4)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The plan file, the output file, the instants or the frame rate, the robot."""
    parser.add_argument("plan", help="plan file (.npz, written by `uvms-plan plan`)")
    parser.add_argument(
        "--out",
        required=True,
        help=f"output file: {', '.join(STILL_FORMATS)} (instants) or "
        f"{', '.join(ANIMATION_FORMATS)} (animation)",
    )
    parser.add_argument("--robot", help="robot preset or file (default: the plan's robot)")
    parser.add_argument(
        "--times", default=None, help="instants [s], comma-separated, e.g. 0,6,12 (stills)"
    )
    parser.add_argument(
        "--n", type=int, default=6, help="number of evenly spaced instants (stills; default 6)"
    )
    parser.add_argument("--columns", type=int, default=3, help="panels per row (stills)")
    parser.add_argument("--fps", type=float, default=10.0, help="frames per second (animation)")
    parser.add_argument(
        "--every",
        type=int,
        default=None,
        help="one frame per EVERY plan nodes (animation; default: real time at --fps)",
    )
    parser.add_argument(
        "--no-contacts",
        action="store_true",
        help="do not check the drawn instants for contact (bodies in contact are magenta)",
    )


def _times(text: str | None) -> list[float] | None:
    if not text:
        return None
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InvalidRequestError(
            f"--times {text!r}: expected comma-separated seconds, e.g. 0,6,12", field="times"
        ) from None


def run(args: argparse.Namespace) -> int:
    """Write the drawing and print what it shows; 0 ok (errors: exit 2 via ``main``)."""
    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in STILL_FORMATS + ANIMATION_FORMATS:
        raise InvalidRequestError(
            f"--out {args.out!r}: unknown suffix {out.suffix!r}; stills "
            f"{', '.join(STILL_FORMATS)}, animations {', '.join(ANIMATION_FORMATS)}",
            field="out",
        )
    if args.n < 1:
        raise InvalidRequestError(f"--n {args.n}: must be >= 1", field="n")
    plan = Plan.load(args.plan)
    robot = models.load_robot(args.robot or plan.robot_name)
    contacts = not args.no_contacts
    if suffix in ANIMATION_FORMATS:
        if args.times:
            raise InvalidRequestError(
                "--times: for still figures; an animation takes --fps and --every", field="times"
            )
        frames = animate_plan(robot, plan, out, fps=args.fps, every=args.every, contacts=contacts)
        print(f"wrote {out}: {frames} frames at {args.fps:g} fps")
        return 0
    panels = draw_instants(
        robot,
        plan,
        out,
        times=_times(args.times),
        n=args.n,
        columns=args.columns,
        contacts=contacts,
    )
    print(f"wrote {out}: {len(panels)} instants")
    for p in panels:
        notes = []
        if p["failed"]:
            notes.append(f"failed {', '.join(p['failed'])}")
        if p["contacts"]:
            notes.append(f"contact {', '.join(p['contacts'])}")
        print(f"  t = {p['t']:.2f} s" + (f": {'; '.join(notes)}" if notes else ""))
    return 0
