"""benchmarks/protocol_check.py compares two trial protocols statistically, scene by scene."""

import pytest

from tests.conftest import load_benchmark


def test_a_change_that_changes_nothing_agrees_and_one_that_breaks_the_grasp_differs(monkeypatch):
    script = load_benchmark("protocol_check", monkeypatch)
    # today's own setting as the "change": the same trials, the same numbers
    same = script.measure(["evaluation.skip_cruise=true"], n_trials=6, n_jobs=1, groups=["magnet"])
    assert [row["scene"] for row in same] == [
        "magnet: flat start",
        "magnet: paper's cutout",
        "magnet: reference optimum",
    ]
    for row in same:
        assert row["n_trials"] == 6 and row["f_today"] == row["f_changed"]
        assert row["f"]["interval"] == (0.0, 0.0) and row["f"]["agree"]
        assert all(entry["agree"] for entry in row["outcomes"].values())
    # a grip too weak to lift the 4 g magnet by friction: the flat finger and the paper's
    # cutout drop it, far outside the noise (the optimum's slot still carries it)
    weak = script.measure(["gripper.max_force=0.01 N"], n_trials=6, n_jobs=1, groups=["magnet"])
    for row in weak[:2]:
        assert row["outcomes"]["success"]["fractions"][1] == 0.0
        assert not row["outcomes"]["success"]["agree"] and not row["f"]["agree"]
    table = script.markdown_tables(weak, ["gripper.max_force=0.01 N"])
    assert "**differs**" in table
    assert "of 3 scenes agree on every measure." in table and "3 of 3" not in table


def test_overrides_of_both_protocols_apply_to_each_and_are_named(monkeypatch):
    script = load_benchmark("protocol_check", monkeypatch)
    both = ["evaluation.engine=mujoco"]
    rows = script.measure(
        ["evaluation.skip_cruise=true"], n_trials=2, n_jobs=1, groups=["magnet"], both=both
    )
    pybullet = script.measure(
        ["evaluation.skip_cruise=true"], n_trials=2, n_jobs=1, groups=["magnet"]
    )
    # both protocols on MuJoCo: the same as each other, not pybullet's numbers
    assert all(row["f_today"] == row["f_changed"] for row in rows)
    assert [row["f_today"] for row in rows] != [row["f_today"] for row in pybullet]
    table = script.markdown_tables(rows, ["evaluation.skip_cruise=true"], both)
    assert "(both protocols with evaluation.engine=mujoco)" in table


def test_the_changed_protocols_trials_are_classed_against_todays_references(monkeypatch):
    """Today's reference ends at the origin, the changed protocol's 3 mm away: a trial
    0.1 mm from the origin is a success against today's reference and misaligned
    against its own (2 mm tolerance); the references are 3 mm apart."""
    from types import SimpleNamespace

    script = load_benchmark("protocol_check", monkeypatch)

    def record(x, is_reference, status="success"):
        pose = (x, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        return SimpleNamespace(
            variant=0, is_reference=is_reference, status=status, pose_after_motion=pose
        )

    today = SimpleNamespace(records=[record(0.0, True), record(1e-4, False)])
    changed = SimpleNamespace(
        records=[record(3e-3, True), record(1e-4, False, "misaligned"), record(0, False, "failure")]
    )
    counts, apart = script.against_references(changed, today, (2e-3, 0.1))
    assert counts == {"success": 1, "failure": 1}
    assert apart == pytest.approx(3e-3)
