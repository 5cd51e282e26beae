"""Progress of a search on stderr: a redrawn bar on a terminal, plain lines when piped or logged."""

from __future__ import annotations

import math
import sys
from typing import Any


class Progress:
    """Progress on stderr: generation, best cost, evaluations, elapsed time and the time left
    at most (the run may converge sooner). On a terminal one line redrawn in place; piped or
    logged, plain lines (a status before the first generation once it has taken
    :data:`PLAIN_AFTER` s, so a quick mistake stays a one-line error; then a generation at most
    every :data:`PLAIN_EVERY` seconds, and the last), so a logged run is never silent."""

    def __init__(self, enabled: bool, total: int, terminal: bool | None = None) -> None:
        import time

        self.enabled = enabled
        self.terminal = sys.stderr.isatty() if terminal is None else terminal
        self.total = total
        self.start = time.monotonic()
        self.first: int | None = None
        self.printed = -math.inf
        self.pending = ""
        self.timer: Any = None

    def _cancel(self) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.timer = None

    def _write(self, text: str) -> None:
        if self.terminal:
            sys.stderr.write(f"\r{text}\033[K")
        else:
            sys.stderr.write(f"pidga: {text}\n")
        sys.stderr.flush()

    def say(self, text: str) -> None:
        """A status line (what pidga is doing before the first generation)."""
        if not self.enabled:
            return
        if self.terminal:
            self._write(text)
            return
        import threading

        self._cancel()
        self.timer = threading.Timer(PLAIN_AFTER, self._write, args=(text,))
        self.timer.daemon = True
        self.timer.start()

    def __call__(self, ga: Any) -> None:
        if not self.enabled:
            return
        import time

        self._cancel()
        now = time.monotonic() - self.start
        if self.first is None:
            self.first = ga.generation - 1  # a resumed run starts past 0
            self.start_gen_time = now
        done = ga.generation - self.first
        per = (now - self.start_gen_time) / max(done - 1, 1) if done > 1 else now
        left = max(self.total - ga.generation, 0) * per
        best = float(getattr(ga, "best_cost", math.nan))
        gained = ga.improvement() if hasattr(ga, "improvement") else None
        recent = "" if gained is None else f"  {-100 * gained:+.2g} % over {ga.window} gen"
        text = (
            f"generation {ga.generation}/{self.total}  best {best:.6g}{recent}  evaluations {ga.evaluations}"
            f"  {_clock(now)} elapsed, at most {_clock(left)} left"
        )
        if self.terminal:
            width = 24
            filled = int(width * ga.generation / max(self.total, 1))
            self._write("[" + "#" * filled + "." * (width - filled) + "] " + text)
        elif now - self.printed >= PLAIN_EVERY:
            self._write(text)
            self.printed, self.pending = now, ""
        else:
            self.pending = text

    def close(self) -> None:
        self._cancel()
        if not self.enabled:
            return
        if self.terminal:
            sys.stderr.write("\n")
        elif self.pending:
            self._write(self.pending)
        sys.stderr.flush()


#: Seconds between two plain progress lines when stderr is not a terminal, and before a status line.
PLAIN_EVERY = 5.0
PLAIN_AFTER = 2.0


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return (
        f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"
        if seconds >= 3600
        else f"{seconds // 60}:{seconds % 60:02d}"
    )
