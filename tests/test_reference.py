"""The committed reference result is re-made by the suite: the bundled magnet optimization,
run as the README's first command runs it, chooses the reference's design and scores its f
within :data:`F_TOLERANCE`.

Why 0.04. On this machine the run is bit-identical to the reference. Another machine's
floating-point arithmetic (another CPU, BLAS or compiler) changes the last bits of a
trial's start, and a grasp is chaotic: the last bits act as a nudge of the start pose,
and a nudge moves each trial's final pose by ~0.1 mm. Such a nudge is what
`benchmarks/reference_nudges.py` measures (and the second test here runs it),
12 nudges (±0.1 µm along x, y, z and ±1 µrad about each axis): measured on 2026-12-25 on
the reference of 15:15, f moved by 0.0002–0.0246 (11 of 12 down: the chosen design is the
best of many noisy evaluations, so its f is the top of its noise). 0.04 is 1.6× the
largest of them; the bootstrap interval of the reference's f is [0.770, 0.781]. A change
of the physics or the search that moves f by more than that is a change of the result,
and the commit that makes it on purpose re-makes the reference (docs/reliability.md).
"""

from __future__ import annotations

import pytest

import gripopt
from gripopt import WorkerOptions
from tests.conftest import MAGNET, load_benchmark

F_TOLERANCE = 0.04


@pytest.fixture()
def script(monkeypatch):
    return load_benchmark("reference_nudges", monkeypatch)


def test_the_bundled_magnet_optimization_remakes_its_reference(tmp_path, script):
    run_dir, family, values, f = script.reference()
    run = gripopt.optimize(MAGNET, out=tmp_path, workers=WorkerOptions(jobs=2))
    assert run.is_completed and run.best.family == family
    found = run.best.values()
    for name, value in values.items():
        assert found[name] == pytest.approx(value, rel=1e-12, abs=1e-15), (
            f"{name}: the run chose {found[name]!r}, the reference ({run_dir.name}) "
            f"{value!r}: re-make results/reference if the change is meant"
        )
    assert run.f == pytest.approx(f, abs=F_TOLERANCE)
    fresh = run.validation["designs"][0]["f_fresh"]
    assert fresh == pytest.approx(f, abs=F_TOLERANCE)


def test_a_nudge_of_every_trial_moves_the_references_f_inside_the_tolerance(
    script,
):
    _, _, values, f = script.reference()
    f_here, rows = script.measure(values)
    assert f_here == pytest.approx(f, abs=5e-5)  # the reference's f, to its 4 digits
    shifts = [abs(row["shift"]) for row in rows]
    assert len(rows) == 12
    # The nudges do move f (the run is chaotic, not frozen), and stay inside the tolerance.
    assert max(shifts) > 1e-4
    assert max(shifts) < F_TOLERANCE
