"""benchmarks/friction_scan.py: the friction limit's scan and its verdict."""

import pytest

from tests.conftest import load_benchmark


@pytest.fixture
def script(monkeypatch):
    return load_benchmark("friction_scan", monkeypatch)


def test_the_verdict_asks_for_dropped_below_held_above_and_one_crossing(script):
    scanned = script.factors(0.95, 1.05, 0.01)
    assert scanned[3] == 0.98 and len(scanned) == 11
    coulomb = [k >= 1.0 for k in scanned]
    assert script.verdict(scanned, coulomb)["passes"]
    # held at 0.97: not dropped below 0.98
    early = [k >= 0.97 for k in scanned]
    assert not script.verdict(scanned, early)["dropped below"]
    # dropped again at 1.04 after holding at 1.03: two more crossings, not held above
    relapse = [k >= 1.0 and k != 1.04 for k in scanned]
    answer = script.verdict(scanned, relapse)
    assert answer["crossings"] == 3 and not answer["held above"] and not answer["passes"]


def test_the_scan_drops_the_box_well_below_the_limit_and_holds_it_well_above(script, capsys):
    # far from the limit both engines obey Coulomb; near it is the script's figure
    script.main(["--low", "0.8", "--high", "1.4", "--step", "0.6"])
    table = capsys.readouterr().out
    for engine in ("pybullet", "mujoco"):
        row = next(line for line in table.splitlines() if line.startswith(f"| {engine} |"))
        assert row.split(" | ")[1:3] == ["-", "H"], row


def test_a_pybullet_variant_scans_pybullet_alone_and_restores_the_production_contacts(
    script, capsys
):
    from gripopt.sim import bodies, world

    production = (bodies.POLYHEDRAL_CONTACTS, dict(world.ENGINE_PARAMETERS), world.set_friction)
    with script.pybullet_variant(["polyhedra", "anchors"], ["frictionERP=0.05"]):
        assert bodies.POLYHEDRAL_CONTACTS == 0
        assert world.ENGINE_PARAMETERS["frictionERP"] == 0.05
        assert world.set_friction is not production[2]
    assert (bodies.POLYHEDRAL_CONTACTS, world.ENGINE_PARAMETERS, world.set_friction) == production
    script.main(["--low", "0.8", "--high", "1.4", "--step", "0.6", "--without", "anchors"])
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ")]
    assert [row.split(" | ")[0] for row in rows[1:]] == ["| pybullet"]
    with pytest.raises(SystemExit, match="no such engine parameter"):
        script.pybullet_variant([], ["numSolverIterations=100"])
