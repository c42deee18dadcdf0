"""Progress lines for long loops (collection, training, evaluation), written through the rule's
log: units done / total, the rate, the elapsed time and the ETA.

Frequency: at most one line every ``every`` seconds (10 by default), plus one line when the
total is reached (or on :meth:`Progress.finish`), so a rule's log grows with its run time, not
with its unit count. Whole lines only: never a carriage-return bar, which a log file would keep
as one ever-growing line.

The rate is the average since the reporter was made (units / elapsed seconds) and the ETA is
(total - done) / rate. Nothing assumes a unit count per episode: a rollout passes an upper
bound on its steps (``upper_bound=True``) and tightens it as episodes end early.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class Progress:
    """Reports ``done`` of ``total`` units (``total`` None: unknown, no ETA) through ``log``.

    Example lines (unit "steps"; with ``upper_bound`` the total and the ETA are bounds)::

        flynn iter 1: 40/160 steps (25%), 1.33 steps/s, 30 s elapsed, ETA 1 min 30 s; loss 0.02
        evaluate flynn blind: 1200/<=4800 steps, 350 steps/s, 3 s elapsed, ETA <=10 s; 2/8 done
    """

    def __init__(
        self,
        log: Callable[[str], None],
        label: str,
        *,
        total: int | None = None,
        unit: str = "steps",
        upper_bound: bool = False,
        every: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.log, self.label, self.unit = log, label, unit
        # Public: a caller whose total is only a bound lowers it as it learns more.
        self.total = total
        self.upper_bound = upper_bound
        self.every = every
        self.clock = clock
        self.done = 0
        self.started = self._last_line = clock()
        self._reported: int | None = None  # ``done`` at the last line written

    def update(self, done: int, detail: str = "") -> None:
        """Record that ``done`` units are finished in all (not an increment); write a line if
        ``every`` seconds passed since the last one, or if ``done`` reached the total."""
        self.done = done
        now = self.clock()
        reached = self.total is not None and done >= self.total and self._reported != done
        if reached or now - self._last_line >= self.every:
            self._write(now, detail)

    def finish(self, detail: str = "") -> None:
        """Write the closing line unless the last line already showed the current count (for
        work whose total was unknown, or that stopped short of it)."""
        if self._reported != self.done:
            self._write(self.clock(), detail)

    def line(self, now: float, detail: str = "") -> str:
        """The progress line as of clock time ``now``."""
        elapsed = now - self.started
        rate = self.done / elapsed if elapsed > 0 else None
        bound = "<=" if self.upper_bound else ""
        if self.total is None:
            parts = [f"{self.done} {self.unit}"]
        elif self.upper_bound:
            parts = [f"{self.done}/<={self.total} {self.unit}"]
        else:
            percent = 100 if self.total <= 0 else min(100, 100 * self.done // self.total)
            parts = [f"{self.done}/{self.total} {self.unit} ({percent}%)"]
        parts.append(f"{_number(rate)} {self.unit}/s" if rate is not None else f"? {self.unit}/s")
        parts.append(f"{_duration(elapsed)} elapsed")
        if self.total is not None:
            left = max(0, self.total - self.done)
            if left == 0:
                parts.append("ETA 0 s")
            elif rate:
                parts.append(f"ETA {bound}{_duration(left / rate)}")
            else:
                parts.append("ETA ?")
        text = f"{self.label}: {', '.join(parts)}"
        return f"{text}; {detail}" if detail else text

    def _write(self, now: float, detail: str) -> None:
        self.log(self.line(now, detail))
        self._last_line, self._reported = now, self.done


def _number(value: float) -> str:
    """Three significant figures below 100 (0.0123, 1.33, 12.3), whole numbers above."""
    return f"{value:.0f}" if value >= 99.95 else f"{value:.3g}"


def _duration(seconds: float) -> str:
    """``42 s``, ``3 min 05 s`` or ``2 h 07 min``."""
    whole = round(seconds)
    if whole < 60:
        return f"{whole} s"
    if whole < 3600:
        return f"{whole // 60} min {whole % 60:02d} s"
    return f"{whole // 3600} h {whole % 3600 // 60:02d} min"
