"""The numerical warnings of one request: :class:`NumericalWarnings`.

Floating-point events (overflow, invalid value, division by zero) of a request are
counted (``np.errstate(call=...)``, per request and thread), not printed; where one
request runs at a time (a worker process) any other ``RuntimeWarning`` is counted too
(``warnings.catch_warnings`` is process-wide). The count goes into the request's log
line (``numerical_warnings=37``); warnings of other kinds are logged once each, as text.
"""

from __future__ import annotations

import contextlib
import logging
import warnings
from collections import Counter
from typing import Any

import numpy as np

__all__ = ["NumericalWarnings"]

log = logging.getLogger("service.processor")


class NumericalWarnings(contextlib.AbstractContextManager):
    """Count the numerical warnings raised inside the ``with`` block.

    Parameters
    ----------
    capture
        Also count Python-level ``RuntimeWarning``s (process-wide: only where one request
        runs at a time).
    """

    def __init__(self, capture: bool = False) -> None:
        self.capture = bool(capture)
        self.events: Counter[str] = Counter()
        self._caught: list[warnings.WarningMessage] = []
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> NumericalWarnings:
        def count(kind: str, _flag: int) -> None:
            self.events[kind] += 1

        self._stack.enter_context(
            np.errstate(divide="call", over="call", invalid="call", call=count)
        )
        if self.capture:
            self._caught = self._stack.enter_context(warnings.catch_warnings(record=True))
            warnings.simplefilter("always", RuntimeWarning)
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stack.close()

    def total(self) -> int:
        """Floating-point events and RuntimeWarnings; logs the other warnings caught."""
        n = sum(self.events.values())
        for w in self._caught:
            if issubclass(w.category, RuntimeWarning):
                n += 1
            else:
                log.warning("%s: %s", w.category.__name__, w.message)
        return n

    def into(self, fields: dict[str, Any]) -> dict[str, Any]:
        """``fields`` with ``numerical_warnings`` when there were any."""
        n = self.total()
        if n:
            fields["numerical_warnings"] = n
        return fields
