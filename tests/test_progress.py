"""Progress bars: only on a terminal, never with --quiet, advanced per step batch."""

import io
import sys

from stent_pymunk import _progress
from stent_pymunk._progress import SimulationBar, bar_wanted
from stent_pymunk.cli import main


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_only_on_a_terminal_and_never_quiet():
    assert bar_wanted(False, _Tty())
    assert not bar_wanted(True, _Tty())
    assert not bar_wanted(False, io.StringIO())  # a pipe or a log: no bar


def test_bar_advances_within_runs(monkeypatch):
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(_progress, "DELAY_S", 0.0)
    with SimulationBar("select", 2, enabled=True) as bar:
        bar.step(0, 2, 0.5, 1.0)
        bar.step(1, 2, 0.5, 1.0)  # half-way through the second of two runs: 75 %
        assert bar._bar.n == 1.5
        bar.write("[1/2] a line above the bar")
    text = err.getvalue()
    assert "select:  75%|" in text and "simulation 2/2" in text
    assert "[1/2] a line above the bar" in text


def test_disabled_bar_draws_nothing_and_prints_lines(capsys):
    bar = SimulationBar("x", 3, enabled=False)
    bar.step(0, 3, 1.0, 2.0)
    bar.write("line")
    bar.close()
    assert not bar.enabled and capsys.readouterr().err == "line\n"


def test_run_draws_a_bar_on_a_terminal(tmp_path, monkeypatch, capsys):
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(_progress, "DELAY_S", 0.0)
    argv = ["run", "round", "--quality", "fast", "--no-picture", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert "round:" in err.getvalue() and "%|" in err.getvalue()
    assert "%|" not in capsys.readouterr().out  # the bar is on stderr only
    err.truncate(0)
    assert main([*argv, "--quiet"]) == 0
    assert err.getvalue() == ""
