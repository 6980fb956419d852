"""Every bundled part is held: the reference trial (no pose error) of every variant of
every bundled task ends held with the task's start design and with each baseline
concept that applies to it (docs/sms.md, "The bevel gear": the gear was not, before it
was turned over)."""

import pytest

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.evidence.baselines import baseline_designs
from gripopt.task import load_task
from tests.conftest import ROOT

TASKS = sorted((ROOT / "tasks").glob("*.yaml"))


@pytest.mark.parametrize("path", TASKS, ids=[p.stem for p in TASKS])
def test_the_reference_trials_are_held_by_the_start_design_and_every_baseline(path):
    task = load_task(path)
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=1)
        start = evaluator.fingers.stage1_design(task.design) or task.design
        designs = {"start": start, **baseline_designs(task, evaluator)}
        outcomes = {
            (concept, variant): result.status
            for concept, design in designs.items()
            for variant, result in enumerate(evaluator.reference_results(design))
        }
    assert len(outcomes) == len(designs) * len(evaluator.parts)
    assert all(status == "held" for status in outcomes.values()), outcomes


@pytest.mark.parametrize("path", TASKS, ids=[p.stem for p in TASKS])
def test_the_planners_top_grasp_of_every_bundled_part_is_held(path):
    """The grasp ``grasp: auto`` would take holds the reference trial of every variant
    with the task's start design; the bevel gear on its table has none: from above,
    every closing direction meets its 30.2° cones, outside the friction cone."""
    from gripopt.planning.grasps import plan_for_task

    task = load_task(path)
    grasps = plan_for_task(task, top_k=1)
    if path.stem == "bevel_gear":
        assert not grasps and grasps.n_outside_cone > 0
        return
    fragment = grasps[0].to_fragment()
    planned = load_task(
        path,
        [
            f"grasp.position=[{', '.join(fragment['position'])}]",
            f"grasp.rotation=[{', '.join(fragment['rotation'])}]",
        ],
    )
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(planned, executor, n_trials=1)
        start = evaluator.fingers.stage1_design(planned.design) or planned.design
        statuses = [result.status for result in evaluator.reference_results(start)]
    assert statuses == ["held"] * len(evaluator.parts)
