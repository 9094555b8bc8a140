"""Progress reporting for long runs: log lines for the workflow's logs, a bar for people.

A log line (``logging.INFO`` on the ``granshear`` logger) is written every ``log_every`` seconds
with the work done and the current state (e.g. collisions done, current T*). When standard error
is a terminal, a tqdm bar is shown too.
"""
from __future__ import annotations

import logging
import sys
import time

log = logging.getLogger("granshear")


class Progress:
    def __init__(self, total: int, desc: str, unit: str = "coll", log_every: float = 10.0,
                 bar: bool | None = None):
        self.total = int(total)
        self.desc = desc
        self.unit = unit
        self.log_every = float(log_every)
        self.t0 = time.perf_counter()
        self._last_log = self.t0
        self._done = 0
        if bar is None:
            bar = sys.stderr.isatty()
        self._bar = None
        if bar:
            from tqdm import tqdm
            self._bar = tqdm(total=self.total, desc=desc, unit=unit, unit_scale=True, leave=False)

    def update(self, done: int, **state) -> None:
        done = int(done)
        if self._bar is not None:
            self._bar.update(done - self._done)
            if state:
                self._bar.set_postfix({k: f"{v:.4g}" if isinstance(v, float) else v
                                       for k, v in state.items()}, refresh=False)
        self._done = done
        now = time.perf_counter()
        if now - self._last_log >= self.log_every:
            self._last_log = now
            self._log(now, state)

    def _log(self, now, state):
        rate = self._done / max(now - self.t0, 1e-12)
        extra = " ".join(f"{k}={v:.5g}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in state.items())
        log.info("%s: %d/%d %s (%.0f %s/s) %s", self.desc, self._done, self.total, self.unit,
                 rate, self.unit, extra)

    def close(self, **state) -> None:
        if self._bar is not None:
            self._bar.close()
        self._log(time.perf_counter(), state)
