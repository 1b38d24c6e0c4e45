"""Several planning methods on one robot / task / fault scenario, side by side.

``scenarios`` reads and checks the scenario files (the named ones ship with the package),
``run`` plans and flies every method (:func:`run_comparison`), ``report`` holds the table,
the paper's claims checked in the run, and the report files.
"""

from planner.comparison.report import TABLE_COLUMNS, format_table, parse_table
from planner.comparison.run import Comparison, run_comparison
from planner.comparison.scenarios import Scenario, list_scenarios, load_scenario

__all__ = [
    "TABLE_COLUMNS",
    "Comparison",
    "Scenario",
    "format_table",
    "list_scenarios",
    "load_scenario",
    "parse_table",
    "run_comparison",
]
