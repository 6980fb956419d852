"""benchmarks/planned_grasps.py plans parts nobody here made and simulates the top grasps."""

from tests.conftest import load_benchmark


def test_the_top_grasps_of_a_nut_and_a_block_are_planned_and_held(monkeypatch):
    script = load_benchmark("planned_grasps", monkeypatch)
    rows = script.measure(["hex_nut", "block"], top_k=2)
    assert [row["part"] for row in rows] == ["hex_nut", "block"]
    for row in rows:
        assert row["planned"] == 2 and len(row["statuses"]) == 2
        assert row["top_held"] and row["statuses"][0] == "held"
        assert row["outside_cone"] > 0 and 0 < row["top_margin_deg"] <= 26.57
    assert rows[0]["faces"] > 12  # the nut's bore is cut: more than a box's 12 faces
    table = script.markdown_table(rows)
    assert table.count("\n") == 4 and "| hex_nut | " in table
