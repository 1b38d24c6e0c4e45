"""Progress of a batch on the terminal: a bar, or one log line per job when not a tty."""

from __future__ import annotations

import sys
import time
from typing import Any

from planner.batch.results import JobRecord

__all__ = ["Progress"]


class Progress:
    """Jobs done / failed / ETA: a bar on a terminal, one log line per job otherwise."""

    def __init__(self, total: int, stream: Any = None, enabled: bool = True) -> None:
        self.total = total
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.done = 0
        self.failed = 0
        self.t0 = time.perf_counter()

    def _eta(self) -> str:
        if self.done == 0:
            return "--:--"
        rate = (time.perf_counter() - self.t0) / self.done
        s = round(rate * (self.total - self.done))
        return f"{s // 60:02d}:{s % 60:02d}"

    def update(self, record: JobRecord) -> None:
        self.done += 1
        self.failed += not record.ok
        if not self.enabled:
            return
        if self.tty:
            width = 30
            fill = int(width * self.done / max(self.total, 1))
            self.stream.write(
                f"\r[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} "
                f"done, {self.failed} failed, ETA {self._eta()} "
            )
            if self.done == self.total:
                self.stream.write("\n")
        else:
            what = "ok" if record.ok else f"FAILED {(record.error or {}).get('code', '')}"
            self.stream.write(
                f"batch: {self.done}/{self.total} {record.id} {what} "
                f"({record.wall_time:.2f} s), {self.failed} failed, ETA {self._eta()}\n"
            )
        self.stream.flush()
