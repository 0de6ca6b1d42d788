"""Progress on long runs: a bar with rate and ETA on a terminal or in a Jupyter notebook,
periodic lines otherwise (CI, batch logs)."""

from __future__ import annotations

import sys
import time

PLAIN_INTERVAL_S = 10.0  # seconds between lines when stderr is not a terminal (CI, batch logs)
BAR_INTERVAL_S = 0.2


def in_notebook() -> bool:
    """Whether this process is a Jupyter kernel (its stderr is no terminal, yet the notebook
    redraws a line on a carriage return).  IPython is not imported here: only looked up."""
    ipython = sys.modules.get("IPython")
    shell = getattr(ipython, "get_ipython", lambda: None)() if ipython is not None else None
    return type(shell).__name__ == "ZMQInteractiveShell"


def _fmt_seconds(s: float) -> str:
    if s != s or s == float("inf"):
        return "?"
    s = int(round(s))
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


class Progress:
    """Counts finished items; ``update(k)`` after each chunk, ``close()`` prints the summary."""

    def __init__(self, total: int, label: str, unit: str = "traj", enabled: bool = True,
                 stream=None, already_done: int = 0):
        self.total = total
        self.label = label
        self.unit = unit
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        # a notebook redraws on "\r" but shows ANSI line erasing as text: pad with spaces
        self.notebook = not self.tty and in_notebook()
        self._width = 0
        self.done = already_done
        self.resumed = already_done
        self.t0 = time.perf_counter()
        self._last = 0.0

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def update(self, k: int) -> None:
        self.done += k
        if not self.enabled:
            return
        now = self.elapsed
        interval = BAR_INTERVAL_S if self.tty or self.notebook else PLAIN_INTERVAL_S
        if now - self._last < interval and self.done < self.total:
            return
        self._last = now
        new = self.done - self.resumed
        rate = new / now if now > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        frac = self.done / self.total if self.total else 1.0
        text = (f"{self.label}: {self.done}/{self.total} {self.unit} ({100 * frac:5.1f}%) "
                f"{rate:,.0f} {self.unit}/s, elapsed {_fmt_seconds(now)}, eta {_fmt_seconds(eta)}")
        if self.tty or self.notebook:
            width = 24
            fill = int(width * frac)
            line = f"[{'#' * fill}{'.' * (width - fill)}] {text}"
            end = "\033[K" if self.tty else " " * max(0, self._width - len(line))
            self._width = len(line)
            self.stream.write(f"\r{line}{end}")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self, workers: int) -> str:
        """Clear the bar and return the summary line (the caller prints it)."""
        wall = self.elapsed
        new = self.done - self.resumed
        rate = new / wall if wall > 0 else 0.0
        resumed = f" ({self.resumed} from checkpoint)" if self.resumed else ""
        summary = (f"{self.label}: {self.done} {self.unit}{resumed} in {wall:.2f} s, "
                   f"{rate:,.0f} {self.unit}/s, {workers} worker{'s' if workers != 1 else ''}")
        if self.enabled and self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()
        elif self.enabled and self.notebook and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
        return summary
