"""The current scenarios: named, printable, planned known and blind, flown in the current."""

from __future__ import annotations

import pytest
import tomllib

from models.errors import InvalidRequestError
from planner.comparison import list_scenarios, load_scenario, run_comparison
from planner.comparison.report import TABLE_COLUMNS
from planner.comparison.scenarios import scenario_text

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

CROSS = [0.0, 0.3, 0.0]


def test_current_scenarios_are_named_and_printable():
    names = list_scenarios()
    assert {"square-cross-current", "square-cross-current-error"} <= set(names)
    assert "square-unified" in names  # the files are still listed
    scn = load_scenario("square-cross-current")
    labels = [m["label"] for m in scn.methods]
    assert len(labels) == 6 and "udmp-nlp (known)" in labels and "udmp-nlp (blind)" in labels
    known = {m["label"]: m.get("environment") for m in scn.methods}
    assert known["udmp-nlp (known)"] == {"current": CROSS} and known["udmp-nlp (blind)"] == {}
    assert scn.simulation["current"] == CROSS
    # --show-scenario prints TOML that loads to the same scenario
    text = scenario_text(scn)
    again = load_scenario({**tomllib.loads(text), "name": scn.name})
    assert again.methods == scn.methods and again.simulation == scn.simulation
    err = load_scenario("square-cross-current-error")
    assert err.simulation["current_error"] == {"speed": 0.1, "direction_deg": 30.0}


def test_scenario_keys_for_currents_are_checked():
    base = {"robot": "paper-uvms", "task": "line", "methods": [{"method": "pseudoinverse"}]}
    with pytest.raises(InvalidRequestError, match="unknown key"):
        load_scenario({**base, "simulation": {"currant": CROSS}})
    scn = load_scenario({**base, "name": "x", "environment": {"current": CROSS}})
    assert scn.environment == {"current": CROSS}


def test_known_and_blind_plans_flown_in_the_cross_current():
    """The closed-form rows of ``square-cross-current`` (the NLP rows are the README's
    table): both flown in 0.3 m/s; only the known plan carries the current."""
    res = run_comparison(
        "square-cross-current",
        methods=["pseudoinverse (known)", "pseudoinverse (blind)"],
        plots=False,
    )
    known, blind = res.rows["pseudoinverse (known)"], res.rows["pseudoinverse (blind)"]
    # a plan's own status: "violations" when the closed form's plan exceeds a thrust limit
    assert known["status"] in ("ok", "violations") and blind["status"] in ("ok", "violations")
    assert known["plan_stats"]["current"]["current"] == CROSS
    assert "current" not in blind["plan_stats"]
    # the same true current in both flights: the drag relative to the water is alike
    ratio = known["sim_metrics"]["drag_norm_integral"] / blind["sim_metrics"]["drag_norm_integral"]
    assert ratio == pytest.approx(1.0, abs=0.1)
    # the plan made for the current expects the drag that the blind plan does not
    assert (
        known["plan_metrics"]["drag_norm_integral"]
        > 1.5 * blind["plan_metrics"]["drag_norm_integral"]
    )
    cols = res.table["columns"]
    assert "use_mean" in cols and "t_resv_s" in cols and len(cols) == len(TABLE_COLUMNS)
    assert 0.0 < known["sim_metrics"]["thrust_use_mean"] <= 1.0 + 1e-9
