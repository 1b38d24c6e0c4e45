"""``compare``: report files, PNGs, JSON == printed table, failed methods, scenario files."""

from __future__ import annotations

import argparse
import json
import os

import numpy as np
import pytest

from models.errors import InvalidRequestError, UnknownNameError
from planner.cli import compare as compare_cli
from planner.comparison import list_scenarios, load_scenario, parse_table, run_comparison

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

SHORT = """
description = "short test scenario: 1 m line in 3 s, one fault"
robot = "paper-uvms"
thrusters = "healey"
seed = 0
noise = "paper"
model_error = 0.05
faults = [{ actuator = "T8", time = 1.5 }]

[task]
name = "line"
params = { length = 1.0, duration = 3.0, direction = [1.0, 1.0, 0.0] }

[[methods]]
method = "pseudoinverse"

[[methods]]
method = "udmp-closed-form"
label = "udmp cf"

[[methods]]
method = "udmp-closed-form"
label = "broken"
options = { no_such_option = 1 }

[[claims]]
text = "UDMP tracks better"
metric = "own_error_rms"
method = "udmp cf"
less_than = "pseudoinverse"

[[claims]]
text = "failed thruster delivers nothing"
metric = "failed_delivered_max"
method = "udmp cf"
at_most = 0.0
"""

PNGS = (
    "path.png",
    "joints.png",
    "thrust.png",
    "power_energy.png",
    "surge_sway.png",
    "postures.png",
)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("cmp")
    scn = d / "short.toml"
    scn.write_text(SHORT)
    out = d / "report"
    res = run_comparison(str(scn), out_dir=out)
    return res, out


def test_files_written(report):
    res, out = report
    for name in ("report.txt", "report.json", "metrics.csv", *PNGS):
        assert (out / name).exists(), name
        assert str(out / name) in res.files, name  # listed in the report's files


def test_pngs_are_real_images(report):
    import matplotlib.image as mpimg

    _, out = report
    for name in PNGS:
        path = out / name
        assert os.path.getsize(path) > 15_000, name
        img = mpimg.imread(path)
        assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 500
        assert float(np.var(img[..., :3])) > 1e-3, name  # not a single colour


def test_json_matches_printed_table(report):
    _res, out = report
    doc = json.loads((out / "report.json").read_text())
    printed = (out / "report.txt").read_text()
    block = next(b for b in printed.split("\n\n") if b.startswith("method "))
    parsed = parse_table(block)
    assert parsed["columns"] == doc["table"]["columns"]
    assert len(parsed["rows"]) == 3
    for a, b in zip(parsed["rows"], doc["table"]["rows"]):
        assert a["method"] == b["method"] and a["status"] == b["status"]
        assert a["values"] == b["values"]
    # and the CSV holds the same numbers
    lines = (out / "metrics.csv").read_text().strip().splitlines()
    assert len(lines) == 4
    first = lines[1].split(",")
    assert [float(x) for x in first[2:] if x] == [
        v for v in doc["table"]["rows"][0]["values"] if v is not None
    ]


def test_failed_method_is_a_row(report):
    res, _ = report
    row = res.rows["broken"]
    assert row["status"] == "failed"
    assert "no_such_option" in row["error"]
    for label in ("pseudoinverse", "udmp cf"):  # the plan's own status: ok or violations
        row = res.rows[label]
        assert row["status"] == row["plan_stats"]["status"] in ("ok", "violations")
        assert (row["status"] == "ok") == row["plan_stats"]["feasible"]


def test_claims_evaluated(report):
    res, _ = report
    by_text = {c["text"]: c for c in res.claims}
    fault = by_text["failed thruster delivers nothing"]
    assert fault["holds"] is True
    track = by_text["UDMP tracks better"]
    assert track["holds"] in (True, False)
    a = res.rows["udmp cf"]["sim_metrics"]["own_error_rms"]
    b = res.rows["pseudoinverse"]["sim_metrics"]["own_error_rms"]
    assert track["holds"] == (a < b)


def test_named_scenarios_parse():
    names = set(list_scenarios())
    assert {
        "square-case1",
        "square-case2",
        "odin-faults",
        "circle-faults-saturation",
        "line-drag",
        "square-unified",
    } <= names
    for n in names:
        scn = load_scenario(n)
        robot = scn.load_robot()
        robot.normalize_faults(scn.faults)
        assert len(scn.methods) >= 2
    uni = load_scenario("square-unified")
    assert uni.model_error == 0.1 and uni.noise == "paper"
    assert [m["method"] for m in uni.methods] == ["pseudoinverse", "udmp-closed-form", "udmp-nlp"]


def test_bad_scenarios(tmp_path):
    with pytest.raises(UnknownNameError):
        load_scenario("no-such-scenario")
    p = tmp_path / "bad.toml"
    p.write_text(SHORT + "\ncolour = 'red'\n")
    with pytest.raises(InvalidRequestError):
        load_scenario(p)


def test_cli_no_sim(tmp_path, capsys):
    scn = tmp_path / "short.toml"
    scn.write_text(SHORT)
    parser = argparse.ArgumentParser()
    compare_cli.add_arguments(parser)
    args = parser.parse_args(
        [str(scn), "--methods", "pseudoinverse", "--no-sim", "--out", str(tmp_path / "o")]
    )
    assert compare_cli.run(args) == 0
    text = capsys.readouterr().out
    assert "pseudoinverse" in text and "broken" not in text
    assert (tmp_path / "o" / "path.png").exists()


def test_compare_all_writes_the_reproduction_page(tmp_path):
    """``uvms-plan compare --all`` on one scenario here (all of them take about two minutes on
    2 cores: docs/paper-reproduction.md): one folder per scenario, the page with the
    claims table (statement, our figure, verdict, why) and the fair figures."""
    from planner.comparison.reproduction import PAGE, run_all

    results, page = run_all(tmp_path, names=["square-case1"], jobs=1, plots=False)
    assert page == tmp_path / PAGE and (tmp_path / "square-case1" / "report.json").exists()
    text = page.read_text()
    scn = load_scenario("square-case1")
    for claim in scn.claims:
        assert claim["text"] in text
    energy = next(c for c in results[0]["claims"] if c["text"].startswith("UDMP uses less"))
    row = next(ln for ln in text.splitlines() if energy["text"] in ln)
    assert {True: "| yes |", False: "| **no** |"}[energy["holds"]] in row
    assert "Fourier series" in row  # the why
    # the row's status is the plan's own (the closed forms exceed the thrust limits here)
    status = results[0]["status"]["udmp-case1"]
    assert status in ("ok", "violations")
    assert f"| udmp-case1 | {status} |" in text and "own RMS [m]" in text
    parser = argparse.ArgumentParser()
    compare_cli.add_arguments(parser)
    args = parser.parse_args(["--all", "--jobs", "1", "--no-plots", "--out", str(tmp_path / "o")])
    assert args.all and args.jobs == 1


def test_the_report_names_an_under_resolved_planning_grid():
    """A method whose plan carries ``stats["grid"]`` gets a line under "planning grids"
    (the default NLP plan of the ramped square: 2.7 nodes per period, flagged)."""
    from planner.comparison.report import _grid_lines
    from planner.tasks import load_task
    from planner.tasks.spectrum import grid_resolution

    square = load_task("square", ramp=True)
    grid = grid_resolution(square, np.linspace(0.0, 12.5, 101)).as_dict()
    rows = {"pseudoinverse": {"plan_stats": {}}, "udmp-nlp": {"plan_stats": {"grid": grid}}}
    lines = _grid_lines(rows)
    assert lines[1] == "planning grids:" and len(lines) == 3
    assert lines[2].startswith("  udmp-nlp: 0.125 s step, 2.7 nodes")
    assert "UNDER-RESOLVED" in lines[2]
    assert _grid_lines({"pseudoinverse": {"plan_stats": {}}}) == []
