"""Progress bars: default redraw rate on a terminal, one redraw per LOG_INTERVAL_S in a job log."""

import io
import sys
import time

from qcsa.progress import LOG_INTERVAL_S, progress_bar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_bar_in_a_log_file_is_throttled(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(sys, "stderr", log)
    bar = progress_bar(range(40), desc="scans")
    assert (bar.mininterval, bar.maxinterval) == (LOG_INTERVAL_S, LOG_INTERVAL_S) and LOG_INTERVAL_S >= 30
    for _ in bar:
        time.sleep(0.02)  # 0.8 s: tqdm's default 0.1 s interval would redraw about 8 times
    # Drawn at the start and once at the end.
    assert log.getvalue().count("scans:") == 2
    assert "40/40" in log.getvalue()


def test_bar_on_a_terminal_keeps_tqdm_defaults(monkeypatch):
    monkeypatch.setattr(sys, "stderr", _Terminal())
    bar = progress_bar(total=3, desc="training")
    assert (bar.mininterval, bar.maxinterval) == (0.1, 10.0)
    bar.close()


def test_disabled_bar_writes_nothing(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(sys, "stderr", log)
    assert list(progress_bar(range(3), disable=True)) == [0, 1, 2]
    assert log.getvalue() == ""
