"""Long steps say they are running, quick ones stay silent."""

from __future__ import annotations

import logging
import time

from gripopt.common.stages import long_step


def _lines(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "gripopt"]


def test_a_quick_step_is_silent(caplog):
    caplog.set_level(logging.INFO, logger="gripopt")
    with long_step("building", first=5.0):
        pass
    assert _lines(caplog) == []


def test_a_long_step_says_it_runs_and_how_long_it_took(caplog):
    caplog.set_level(logging.INFO, logger="gripopt")
    with long_step("decomposing the part", first=0.05, repeat=0.1):
        time.sleep(0.33)
    lines = _lines(caplog)
    assert 2 <= sum(line.startswith("decomposing the part: running, ") for line in lines) <= 4
    assert lines[-1].startswith("decomposing the part: done in 0.3")
    # every line is marked for stderr, where the CLI prints progress
    assert all(getattr(r, "gripopt_stderr", False) for r in caplog.records if r.name == "gripopt")


def test_a_step_that_fails_still_ends_its_notices(caplog):
    caplog.set_level(logging.INFO, logger="gripopt")
    try:
        with long_step("building", first=0.01, repeat=0.01):
            time.sleep(0.05)
            raise ValueError("boom")
    except ValueError:
        pass
    n_lines = len(_lines(caplog))
    time.sleep(0.05)
    assert len(_lines(caplog)) == n_lines  # the notice thread has stopped
    assert _lines(caplog)[-1].startswith("building: stopped after")
