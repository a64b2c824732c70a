"""Progress display for sweeps (stderr; off in JSON mode and with --quiet)."""

from __future__ import annotations

import sys
import time


class progress_bar:
    """Minimal progress bar on stderr: ``with progress_bar(n, "map") as bar: bar(1)``.

    Prints nothing when ``disable`` is true or stderr is not a terminal and the run
    is short (< 1 s).
    """

    def __init__(self, total: int, desc: str, disable: bool = False):
        self.total, self.desc, self.disable = total, desc, disable
        self.done, self.t0, self._last = 0, time.perf_counter(), 0.0

    def __enter__(self):
        return self

    def __call__(self, n: int = 1) -> None:
        self.done += n
        now = time.perf_counter()
        if self.disable or now - self.t0 < 1.0 or (now - self._last < 0.2 and self.done < self.total):
            return
        self._last = now
        frac = self.done / max(self.total, 1)
        bar = "#" * int(30 * frac)
        eta = (now - self.t0) / max(frac, 1e-9) * (1 - frac)
        sys.stderr.write(f"\r{self.desc}: [{bar:<30}] {self.done}/{self.total}  eta {eta:5.1f} s")
        sys.stderr.flush()

    def __exit__(self, *exc):
        if not self.disable and time.perf_counter() - self.t0 >= 1.0:
            sys.stderr.write("\n")
        return False
