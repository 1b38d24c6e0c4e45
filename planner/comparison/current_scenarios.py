"""Comparison scenarios in an ocean current (TOML text, named like the scenario files).

* ``square-cross-current``: the ramped square of ``square-unified`` (paper-uvms, T1 + T5
  failing at 6 s, section-7.3 limits, the paper's noise, 10 % model error, Healey
  thrusters) in a 0.3 m/s cross current (towards east, across the vehicle's heading):
  every method planned knowing the current and planned blind (still water), all flown
  in the current.
* ``square-cross-current-error``: the same plans made knowing 0.3 m/s, flown in a current
  that differs from it: a seeded error of up to 0.1 m/s and 30 deg, and a Gauss-Markov
  disturbance of 0.05 m/s with a 60 s correlation time.

``uvms-plan compare square-cross-current --show-scenario`` prints one to copy and edit;
:func:`planner.comparison.scenarios.load_scenario` reads them by name.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["SCENARIOS"]

_LIMITS = """
[actuator_limits]
T1 = [-400.0, 400.0]
T2 = [-400.0, 400.0]
T3 = [-400.0, 400.0]
T4 = [-400.0, 400.0]
T5 = [-200.0, 200.0]
T6 = [-200.0, 200.0]
T7 = [-200.0, 200.0]
T8 = [-200.0, 200.0]
J1 = [-200.0, 200.0]
J2 = [-100.0, 100.0]
J3 = [-50.0, 50.0]

[task]
name = "square"
params = { ramp = true }
"""


def _methods(known: bool, blind: bool) -> str:
    out = []
    for method in ("pseudoinverse", "udmp-closed-form", "udmp-nlp"):
        if known:
            out.append(
                f'[[methods]]\nmethod = "{method}"\nlabel = "{method} (known)"\n'
                "environment = { current = [0.0, 0.3, 0.0] }\n"
            )
        if blind:
            out.append(
                f'[[methods]]\nmethod = "{method}"\nlabel = "{method} (blind)"\n'
                "environment = {}\n"
            )
    return "\n".join(out)


_HEAD = """robot = "paper-uvms"
thrusters = "healey"
noise = "paper"
model_error = 0.1
seed = 0
faults = [{ actuator = "T1", time = 6.0 }, { actuator = "T5", time = 6.0 }]
"""

_CROSS_TEXT = (
    "Ramped square, T1 + T5 fail at 6 s, in a 0.3 m/s cross current (towards east): each "
    "method planned knowing the current and planned blind (still water), all flown in the "
    "current; section-7.3 limits, paper noise, 10 % model error"
)
_ERROR_TEXT = (
    "Ramped square, T1 + T5 fail at 6 s, planned for a 0.3 m/s cross current, flown in one "
    "that differs: seeded error up to 0.1 m/s and 30 deg, Gauss-Markov disturbance "
    "0.05 m/s, 60 s"
)

_CROSS = f"""description = "{_CROSS_TEXT}"
reference = "issue 15 (beyond the paper: it has no currents)"
{_HEAD}
[simulation]
current = [0.0, 0.3, 0.0]
{_LIMITS}
{_methods(known=True, blind=True)}
[[claims]]
text = "the NLP planned in the current keeps its plan inside the limits"
metric = "plan.thrust_peak_ratio_max"
method = "udmp-nlp (known)"
at_most = 1.0

[[claims]]
text = "knowing the current, the NLP tracks better than planned blind"
metric = "ee_error_rms"
method = "udmp-nlp (known)"
less_than = "udmp-nlp (blind)"

[[claims]]
text = "knowing the current, the NLP uses less electrical energy than planned blind"
metric = "energy"
method = "udmp-nlp (known)"
less_than = "udmp-nlp (blind)"

[[claims]]
text = "knowing the current, the NLP spends less time inside the thrust reserve than blind"
metric = "time_in_reserve"
method = "udmp-nlp (known)"
less_than = "udmp-nlp (blind)"
"""

_ERROR = f"""description = "{_ERROR_TEXT}"
reference = "issue 15 (beyond the paper: it has no currents)"
{_HEAD}
[simulation]
current = [0.0, 0.3, 0.0]
current_error = {{ speed = 0.1, direction_deg = 30.0 }}
current_disturbance = {{ std = 0.05, time_constant = 60.0 }}
{_LIMITS}
{_methods(known=True, blind=False)}
[[claims]]
text = "planned for 0.3 m/s, the NLP still tracks within 5 cm RMS in the water that differs"
metric = "ee_error_rms"
method = "udmp-nlp (known)"
at_most = 0.05
"""

#: Scenario name -> its TOML text.
SCENARIOS: Mapping[str, str] = MappingProxyType(
    {"square-cross-current": _CROSS, "square-cross-current-error": _ERROR}
)
