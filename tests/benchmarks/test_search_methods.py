"""benchmarks/search_methods.py runs every method within one small trial budget."""

from tests.conftest import MAGNET, load_benchmark

#: The auto search's global screen always runs, and it has at least 8 designs: on a
#: single-step trial set (5 trials) a budget under 8 designs would be overrun by design.
BUDGET_DESIGNS = 8


def _load_script(monkeypatch):
    return load_benchmark("search_methods", monkeypatch)


def test_every_method_stays_within_the_budget(tmp_path, monkeypatch):
    script = _load_script(monkeypatch)
    # One worker in this process: for 6-trial batches a pool costs more than it saves.
    rows = script.measure(
        MAGNET, BUDGET_DESIGNS, ["evaluation.n_trials=5"], store=tmp_path / "store", n_jobs=1
    )
    assert [row["method"] for row in rows] == list(script.METHODS)
    budget = rows[0]["budget_trials"]
    assert budget == BUDGET_DESIGNS * 6  # 5 perturbed trials and the reference
    for row in rows:
        assert row["budget_trials"] == budget
        assert 0 < row["trials_used"] <= budget, row
        assert row["highest_f"] is not None and 0.0 <= row["highest_f"] <= 1.0, row
        assert row["wall_time_s"] >= 0.0
    table = script.markdown_table(rows)
    assert all(f"| {method} |" in table for method in script.METHODS)
