"""Progress bars on stderr for the commands that simulate (``run``, ``select``, ``sizes``).

A bar advances per step batch of the engines (their ``progress(t_s, t_max_s)`` callback, see
``engines/_run.py``), not per finished simulation. It is drawn with tqdm (a well-kept library:
rate, remaining time and terminal width handled), only on a terminal, only when the work takes
longer than about a second, and never with ``--quiet``; otherwise nothing is imported or drawn,
so pipes, logs and tests see no bar.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

__all__ = ["SimulationBar", "bar_wanted"]

#: A bar appears only once the work has taken this long, s.
DELAY_S = 1.0


def bar_wanted(quiet: bool, stream: TextIO | None = None) -> bool:
    """Whether to draw a bar: not ``quiet`` and ``stream`` (default stderr) is a terminal."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return not quiet and callable(isatty) and bool(isatty())


class SimulationBar:
    """One bar over ``n_runs`` simulations, advanced within each run by its simulated time.

    Parameters
    ----------
    desc : str
        Label in front of the bar.
    n_runs : int
        Simulations the bar covers.
    enabled : bool
        False: every method does nothing (and tqdm is not imported).
    """

    def __init__(self, desc: str, n_runs: int, *, enabled: bool) -> None:
        self._bar: Any = None
        self._n_runs = max(int(n_runs), 1)
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self._n_runs,
                desc=desc,
                file=sys.stderr,
                delay=DELAY_S,
                leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix} [{elapsed}<{remaining}]",
                postfix=f"simulation 1/{self._n_runs}",
            )

    @property
    def enabled(self) -> bool:
        """Whether a bar is drawn."""
        return self._bar is not None

    def step(self, index: int, total: int, t_s: float, t_max_s: float) -> None:
        """Run ``index`` (0-based) of ``total`` has simulated ``t_s`` of at most ``t_max_s``."""
        if self._bar is None:
            return
        if total != self._n_runs:
            self._n_runs = self._bar.total = max(int(total), 1)
        frac = min(max(t_s / t_max_s, 0.0), 1.0) if t_max_s > 0 else 0.0
        self._bar.set_postfix_str(f"simulation {index + 1}/{self._n_runs}", refresh=False)
        self._bar.update(index + frac - self._bar.n)

    def run_step(self, t_s: float, t_max_s: float) -> None:
        """The ``progress(t_s, t_max_s)`` callback of a single simulation (``run``)."""
        self.step(0, 1, t_s, t_max_s)

    def finished(self, done: int, total: int) -> None:
        """``done`` of ``total`` runs have finished (a run may settle before ``t_max_s``)."""
        if self._bar is not None:
            self._bar.update(done - self._bar.n)

    def write(self, line: str) -> None:
        """Print a line on stderr without breaking the bar."""
        if self._bar is None:
            print(line, file=sys.stderr, flush=True)
        else:
            self._bar.write(line, file=sys.stderr)

    def close(self) -> None:
        """Remove the bar (idempotent)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> SimulationBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
