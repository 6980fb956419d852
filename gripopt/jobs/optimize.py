"""``optimize``: the main job, one optimization run of a task and its run directory.

The search itself — store-backed evaluation, resume, the auto search's race, the
validation of the best designs — is :mod:`gripopt.search.run`; this module writes the
run directory from the store (:func:`write_outputs`, which is also what
``gripopt report RUN_DIR`` calls; docs/decisions.md) and holds the job :func:`optimize`
(the ``gripopt optimize`` command), which returns a :class:`RunResult`.
:func:`run_optimization` is the search and the files on a given evaluator and store.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import shlex
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.common.units import display_unit, format_si, format_si_exact
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.finger_files import PRINT_SHEET, print_sheet_lines
from gripopt.evaluation.quality import INDEX_LABELS
from gripopt.evaluation.records import NOT_RECORDED, trials_csv
from gripopt.geometry.finger import FingerGeometry, fallback_description
from gripopt.jobs._base import (
    STL_UNIT_NAMES,
    JobError,
    JobResult,
    Progress,
    ProgressCounter,
    check_units,
    check_writable,
    make_executor,
    resolve_task,
    warn,
    warn_limits,
)
from gripopt.search import optimizers, race
from gripopt.search.run import (
    RunError,
    RunSummary,
    _ordered,
    check_output_root,
    planned_evaluations,
    run_search,
)
from gripopt.search.store import Store
from gripopt.task import (
    DESIGN_VARIABLES,
    STAGE1_FAMILIES,
    Design,
    Task,
    to_yaml,
)

RESOLVED_TASK = "task.resolved.yaml"


def run_optimization(
    task: Task,
    evaluator: Evaluator,
    store: Store,
    root: Path,
    *,
    method: str | None = None,
    resume: bool = False,
    on_point: Callable[[optimizers.Point], None] | None = None,
    on_trials: Callable[[int], None] | None = None,
    on_leader: Callable[..., None] | None = None,
    units: str = "mm",
) -> RunSummary:
    """The search of the task's design space (:func:`gripopt.search.run.run_search`,
    whose parameters these are), then the run directory's files, rebuilt from the store
    (finger STLs in ``units``: "mm", what slicers read, or "m")."""
    summary = run_search(
        task,
        evaluator,
        store,
        root,
        method=method,
        resume=resume,
        on_point=on_point,
        on_trials=on_trials,
        on_leader=on_leader,
    )
    if summary.status != "completed":
        return summary
    try:
        files = write_outputs(
            store, summary.run_id, task, evaluator, wall_time=summary.wall_time, units=units
        )
    except OSError as error:
        run_dir = summary.run_dir
        rebuild = (
            f"rebuild them with 'gripopt report {run_dir}'"
            if (run_dir / RESOLVED_TASK).is_file()
            else "run the same optimization again: every evaluation comes from the store"
        )
        raise RunError(
            f"run {summary.run_id} is complete in the store {store.path}, but its files "
            f"could not be written ({error.strerror}: {error.filename}); free the space or "
            f"fix the permissions, then {rebuild}"
        ) from None
    return dataclasses.replace(summary, files=tuple(files))


# ---------------------------------------------------------------------------------------
# Outputs


def resolved_task_document(task: Task, run_dir: Path) -> dict:
    """The task document after overrides, its mesh paths relative to ``run_dir``.

    Relative paths keep a run directory loadable when the whole tree moves (a clone of
    the repository, a copied results folder); a mesh the task named by an absolute path
    stays absolute, so the run directory alone can move too.
    """
    document = json.loads(json.dumps(task.raw, default=str))
    obj = document.setdefault("object", {})
    base = task.source.parent.resolve()

    def relative(mesh: str) -> str:
        if Path(mesh).is_absolute():
            return mesh
        return os.path.relpath((base / mesh).resolve(), run_dir.resolve())

    obj["mesh"] = relative(task.object.mesh)
    if task.object.variants:
        obj["variants"] = [relative(p) for p in task.object.variants]
    document["name"] = task.name
    return document


def tie_lines(ties: list[dict], points: list[dict], task: Task) -> list[str]:
    """The auto search's ties as sentences: each design the paired comparison cannot
    separate from the highest f, with f and the interval of its difference."""
    if len(ties) < 2:
        return []
    lines = [
        f"{len(ties)} designs tie with the highest f on the whole trial set (paired "
        "95 % interval of the difference contains 0); chosen among them: more compact "
        "(K), then less material (V), then lower stress (T), each by more than "
        f"{race.PREFERENCE_TOLERANCE:g}, then the higher f"
    ]
    for tie in ties:
        design = task.design.with_values(points[tie["index"]]["point"]["values"])
        low, high = tie["difference"]
        lines.append(
            f"{design.describe()}: f {tie['objective']:.4f}, difference [{low:+.4f}, {high:+.4f}]"
        )
    return lines


def best_fragment(
    design: Design, document: dict, validation: dict | None = None, ties: Sequence[str] = ()
) -> str:
    """``best.yaml``: a task-file fragment (``finger:``) that ``evaluate --design`` accepts,
    with the search's and the validation's figures as comments. The values read back
    bit for bit: the physics is sensitive to 0.1 µm, and a rounded design would not
    reproduce the run's figures."""
    finger = {"family": design.family}
    for name, value in design.values().items():
        finger[name] = format_si_exact(value, DESIGN_VARIABLES[name].dimension)
    header = [
        "# Best design of the run; merge into a task file or pass to",
        "#   gripopt evaluate TASK --design best.yaml",
        f"# objective f = {document['objective']:.4f}",
        "# indices: "
        + ", ".join(f"{k} {v:.3f}" for k, v in _ordered(document["indices"]) if v is not None),
    ]
    header += [f"# {line}" for line in validation_lines(validation)]
    header += [f"# {line}" for line in ties]
    return "\n".join(header) + "\n" + to_yaml({"finger": finger})


def validation_lines(validation: dict | None) -> list[str]:
    """The validation of a run's best design, and its warnings, as sentences."""
    if not validation or not validation.get("designs"):
        return []
    best = validation["designs"][0]
    if best["f_fresh"] is None:
        lines = [
            f"validated on the search set only: the {validation['generator']} trial set is "
            f"the same for every seed, so no fresh set can be drawn; f {best['f_search']:.4f} "
            f"{_interval_text(best['f_search_interval'])}, S {best['S_search']:.3f} "
            f"{_interval_text(best['S_search_interval'])} ({validation['n_trials_total']} "
            "trials: the perturbed ones and each variant's reference)"
        ]
        return lines + [f"warning: {text}" for text in validation.get("warnings", ())]
    lines = [
        f"validated: f on the search set {best['f_search']:.4f} "
        f"{_interval_text(best['f_search_interval'])}, on a fresh set (seed "
        f"{validation['seed']}, {validation['n_trials']} trials per variant) "
        f"{best['f_fresh']:.4f} {_interval_text(best['f_fresh_interval'])}; S on the fresh "
        f"set {best['S_fresh']:.3f} {_interval_text(best['S_fresh_interval'])}"
    ]
    return lines + [f"warning: {text}" for text in validation.get("warnings", ())]


def history_rows(
    points: list[dict],
    variables: list[str],
    zero_reasons: dict[str, list[str]],
    collision_models: dict[str, str],
) -> list[dict]:
    """One row per point; ``zero_reasons`` maps an evaluation key to why its f = 0,
    ``collision_models`` to its collision model ("" for a design never simulated)."""
    rows = []
    for entry in points:
        point = entry["point"]
        row = {"index": point["index"], "stage": point["stage"]}
        for name in variables:  # display units, named in the header as trials.csv does
            unit, size = display_unit(DESIGN_VARIABLES[name].dimension)
            row[f"{name}_{unit}"] = point["values"][name] / size
        row["objective"] = point["objective"]
        row.update(dict(_ordered(point["indices"])))
        row["why f = 0"] = "; ".join(zero_reasons.get(entry["key"], ()))
        row["collision model"] = collision_models.get(entry["key"], "")
        rows.append(row)
    return rows


def run_history(
    store: Store, run_id: str, task: Task, points: list[dict] | None = None
) -> list[dict]:
    """The rows of a run's ``history.csv``: one per point, with why f = 0 where it is and
    the collision model each design was simulated on."""
    points = store.run_points(run_id) if points is None else points
    zero_reasons, collision_models = {}, {}
    for key in dict.fromkeys(entry["key"] for entry in points):
        evaluation = store.get_evaluation(key) or {}
        zero_reasons[key] = evaluation.get("zero_reasons", [])
        collision_models[key] = collision_model_of(evaluation)
    return history_rows(points, [b.name for b in task.free], zero_reasons, collision_models)


def collision_model_of(document: dict) -> str:
    """The collision model of a stored evaluation: "" when it was never simulated,
    ``not recorded`` when it was stored before evaluations named theirs."""
    if not document or "infeasible" in document:
        return ""
    return document.get("collision_model", NOT_RECORDED)


def fallback_lines(rows: list[dict]) -> list[str]:
    """A note on the points of a run's history simulated on a fallback collision model
    (none when every design ran on exact pieces)."""
    models = Counter(
        row["collision model"] for row in rows if fallback_description(row["collision model"])
    )
    if not models:
        return []
    n_simulated = sum(1 for row in rows if row["collision model"])
    counts = ", ".join(f"{model} {n}" for model, n in sorted(models.items()))
    return [
        f"note: {sum(models.values())} of {n_simulated} simulated points ran on a fallback "
        f"collision model ({counts}; the collision model column of history.csv says "
        "which); a difference in f between them and the designs on exact pieces may be "
        "the model's"
    ]


def write_outputs(
    store: Store,
    run_id: str,
    task: Task,
    evaluator: Evaluator,
    wall_time: float | None = None,
    units: str = "mm",
    run_dir: Path | None = None,
) -> list[Path]:
    """(Re)build every file of a run directory from the store (finger STLs in ``units``)
    into the run's directory, or ``run_dir``; returns the paths written."""
    from gripopt.evaluation.finger_files import write_fingers
    from gripopt.report import html, plots

    run = store.get_run(run_id)
    run_dir = Path(run["run_dir"] if run_dir is None else run_dir)
    points = store.run_points(run_id)
    best_entry = max(points, key=lambda e: (e["point"]["objective"], -e["point"]["index"]))
    if run.get("best") and run["best"].get("index") is not None:
        best_entry = points[run["best"]["index"]]
    best_point = best_entry["point"]
    design = task.design.with_values(best_point["values"])
    document = store.get_evaluation(best_entry["key"])
    trials = store.get_trials(best_entry["key"])

    write_text_atomic(run_dir / RESOLVED_TASK, to_yaml(resolved_task_document(task, run_dir)))
    best_record = run.get("best") or {}
    validation = best_record.get("validation")
    ties = best_record.get("ties") or []
    write_text_atomic(
        run_dir / "best.yaml",
        best_fragment(design, document, validation, tie_lines(ties, points, task)),
    )
    geometry = evaluator.geometry(design)
    fingers = write_fingers(geometry, design, task, run_dir / "fingers", run_dir, units=units)
    written = [run_dir / RESOLVED_TASK, run_dir / "best.yaml"]
    collision_model = collision_model_of(document)
    written += [run_dir / "fingers" / name for name in fingers.names[:-1]]
    written.append(run_dir / fingers.names[-1])  # gripper.urdf
    stage_images, stage_rows = [], []
    if design.family in STAGE1_FAMILIES:
        from gripopt.jobs.sms import write_stage1

        stage = evaluator.fingers.stage
        pictures = write_stage1(stage, run_dir)
        written += [run_dir / "selection.json", *(run_dir / "plots" / name for name in pictures)]
        stage_images = [
            ("Stage 1: A(B, t) and the feasible set (SMS paper §3.3)", pictures["feasibility.png"]),
            ("Stage 1: the part, its variants and the SMS envelope", pictures["envelope.png"]),
        ]
        sel = stage.selection
        stage_rows = [
            (
                "stage 1 (SMS selection)",
                f"B* = {sel.B * 1e3:.2f} mm, t* = {sel.t * 1e3:.2f} mm, "
                f"A* = {sel.A * 1e6:.1f} mm² ≥ Amin {sel.Amin * 1e6:.1f} mm², "
                f"H = {sel.H * 1e3:.2f} mm",
            ),
            (
                "stage 2",
                f"{run['method']} search of the design variables by the simulated "
                "objective, from (B*, t*)",
            ),
        ]
    rows = run_history(store, run_id, task, points)
    write_text_atomic(run_dir / "history.csv", _csv(rows))
    write_text_atomic(run_dir / "trials.csv", trials_csv(trials, collision_model))

    variables = [
        {
            "name": b.name,
            "lower": b.lower,
            "upper": b.upper,
            "dimension": DESIGN_VARIABLES[b.name].dimension,
        }
        for b in task.free
    ]
    weights = task.objective.weights.as_dict()
    # The auto search's slices through its chosen design (on a fidelity step), else every
    # point on the whole set (a coordinate search's slices among them).
    auto_slices = [
        e["point"]
        for e in points
        if e["point"].get("slice_variable") and e["point"].get("n_trials")
    ]
    whole_set = [
        e["point"] for e in points if e["point"].get("n_trials") in (None, evaluator.n_samples)
    ]
    slices = plots.slices_data(auto_slices or whole_set, variables, weights, best_point["values"])
    slices_png = plots.figure_png_bytes(plots.plot_slices(slices))
    history_png = plots.figure_png_bytes(
        plots.plot_history(plots.history_data([e["point"] for e in points])).figure
    )
    write_bytes_atomic(run_dir / "plots" / "slices.png", slices_png)
    write_bytes_atomic(run_dir / "plots" / "history.png", history_png)
    search_images = []
    race = best_record.get("race") or []
    if race:
        from gripopt.report import search_plots

        space = search_plots.design_space_data(
            [e["point"] for e in points],
            variables,
            best_point["values"],
            [t["index"] for t in ties],
        )
        space_png = plots.figure_png_bytes(search_plots.plot_design_space(space))
        race_png = plots.figure_png_bytes(
            search_plots.plot_race(search_plots.race_data(race, [e["point"] for e in points]))
        )
        write_bytes_atomic(run_dir / "plots" / "design_space.png", space_png)
        write_bytes_atomic(run_dir / "plots" / "race.png", race_png)
        written += [run_dir / "plots" / "design_space.png", run_dir / "plots" / "race.png"]
        search_images = [
            (
                "Every evaluated design, coloured by f (large dots: on the whole trial set); "
                "the ties ringed, the chosen design starred",
                space_png,
            ),
            (
                "The race: each contender's f with its 95 % interval at each fidelity step "
                "(red: dropped as worse than the leader)",
                race_png,
            ),
        ]
    grasp_png, finger_png = _best_design_pictures(task, evaluator, design, geometry, fingers.meshes)
    write_bytes_atomic(run_dir / "plots" / "grasp.png", grasp_png)
    write_bytes_atomic(run_dir / "plots" / "finger.png", finger_png)

    report = {
        "title": f"gripopt — {task.name}: {design.family} fingers",
        "summary": [
            ("task", str(task.source)),
            (
                "part",
                f"{task.part.path.name}, {format_si(task.object.mass, 'mass')}, "
                f"μ = {task.object.friction:g}, nominal + {len(task.variants)} variant(s)",
            ),
            (
                "gripper",
                f"stroke {format_si(task.gripper.stroke, 'length')}, "
                f"force {task.gripper.max_force:g} N",
            ),
            (
                "grasp",
                "position "
                + ", ".join(format_si(v, "length") for v in task.grasp.position)
                + "; rotation "
                + ", ".join(format_si(v, "angle") for v in task.grasp.rotation)
                + (
                    " (planned: grasp: auto)"
                    if "planning_seed" in (task.raw.get("grasp") or {})
                    else ""
                ),
            ),
            ("finger family", design.family),
            ("method", run["method"]),
            ("seed", str(evaluator.seed)),
            (
                "trials per evaluation",
                f"{document['n_trials']} perturbed + {len(evaluator.parts)} reference",
            ),
            ("evaluations", str(len(points))),
            ("run", run_id),
            ("collision model", _collision_model_text(collision_model)),
        ]
        + [("collision model", line) for line in fallback_lines(rows)]
        + stage_rows
        + [("coverage", evaluator.coverage_note())]
        + [("ties", line) for line in tie_lines(ties, points, task)]
        + [("validation", line) for line in validation_lines(validation)]
        + [("warning", text) for text in evaluator.fingers.stage1_bound_warnings()]
        + [("why f = 0", text) for text in document.get("zero_reasons", ())]
        + (
            [
                (
                    "stopped early",
                    "every design of the first batch (slice, simplex, "
                    "population or screen) scored f = 0",
                )
            ]
            if best_record.get("stop_reason") == "zero_objective"
            else []
        )
        + [tuple(line.split(": ", 1)) for line in fingers.lines(task.gripper.min_wall)]
        + ([("wall time", f"{wall_time:.1f} s")] if wall_time is not None else []),
        "best": [
            (name, format_si(value, DESIGN_VARIABLES[name].dimension))
            for name, value in design.values().items()
        ],
        "indices": _index_rows(document, weights),
        "images": [
            (
                "The best fingers with the part seated at its grasp pose: the contact region "
                "in orange, the mount's holes and the main dimensions labelled; right, the left "
                "finger's inner face seen along the closing axis",
                grasp_png,
            ),
            (
                "The best finger, cut through its middle (y = 0), its design variables labelled",
                finger_png,
            ),
        ]
        + stage_images
        + [
            (_slices_caption(race, auto_slices), slices_png),
            ("Objective of every evaluation", history_png),
        ]
        + search_images,
        "history": rows,
        "history_columns": list(rows[0]) if rows else [],
        "files": [
            *(
                (f"fingers/{name}", f"printable finger part, STL in {STL_UNIT_NAMES[units]}")
                for name in fingers.checks
            ),
            (
                f"fingers/{PRINT_SHEET}",
                "how to print each part: orientation, overhangs, thinnest wall, volume and mass",
            ),
            ("", f"finger volume {format_si(geometry.volume, 'volume')} each"),
            ("gripper.urdf", "two-finger gripper with these fingers (SI, meshes scaled)"),
            ("best.yaml", "the best design as a task-file fragment"),
            ("history.csv", "every evaluation with all indices"),
            ("trials.csv", "every trial of the best design"),
        ],
        "reproduce": f"gripopt optimize {run_dir / RESOLVED_TASK}",
    }
    html.write_report(report, run_dir / "report.html")
    written += [run_dir / name for name in ("history.csv", "trials.csv")]
    written += [
        run_dir / "plots" / name
        for name in ("slices.png", "history.png", "grasp.png", "finger.png")
    ]
    return [*written, run_dir / "report.html"]


def _slices_caption(race: list, auto_slices: list[dict]) -> str:
    """The report's caption of ``plots/slices.png``: which slices it draws."""
    if auto_slices:
        return (
            f"Slices of the design space through the chosen design, on the first "
            f"{auto_slices[0]['n_trials']} trials of the set (cutout paper, Fig. 4)"
        )
    if race:
        return (
            "f of every design on the whole trial set against each variable, the "
            "chosen design marked (a sweep or factorial set has no cheaper step to "
            "slice on)"
        )
    return "Slices of the design space (cutout paper, Fig. 4)"


def _collision_model_text(model: str) -> str:
    """The report's line on the best design's collision model."""
    fallback = fallback_description(model)
    if fallback is None:
        return f"{model} (the best design's)"
    return f"{model} (the best design's: a fallback, {fallback})"


def _best_design_pictures(
    task: Task, evaluator: Evaluator, design: Design, geometry, printed: dict
):
    """PNGs of the best fingers with the part seated between them (a shaded view and
    one along the closing axis, the mount's holes, the contact region and the main
    dimensions labelled) and of the finger's section with its design variables;
    ``printed``: the mounted meshes :func:`write_fingers` wrote, by file name."""
    import numpy as np
    import trimesh

    from gripopt.report import finger_figure, grasp_picture, grasp_seating, plots

    holes = evaluator.fingers.holes
    parts = {"left.stl": "finger", "left_base.stl": "base", "left_insert.stl": "insert"}
    meshes = {parts[name]: mesh for name, mesh in printed.items() if name in parts}
    section = finger_figure.finger_section_data(
        meshes,
        tuple(design.describe().split(", ")),
        finger_figure.slot_of(design.values(), design.family, task.finger.cut_position),
        f"{design.family} finger (left), section at y = 0",
    )
    figure = finger_figure.plot_finger_section(section).figure
    # Both fingers in the left-finger frame, each whole (a base with its insert).
    if isinstance(geometry, FingerGeometry):
        sides = [printed["left.stl"]] * 2  # the right one is the left one turned about z
    elif "left.stl" in printed:  # nominal_cut: rigid fingers, no insert
        sides = [printed["left.stl"], printed["right.stl"]]
    else:
        sides = [
            trimesh.util.concatenate([printed[f"{side}_base.stl"], printed[f"{side}_insert.stl"]])
            for side in ("left", "right")
        ]
    bounds = np.asarray(sides[0].bounds)
    marks = [
        grasp_seating.HoleMark(
            _hole_label(hole), tuple(hole.centre(bounds)), tuple(hole.direction()), hole.diameter
        )
        for hole in holes
    ]
    picture = grasp_seating.grasp_picture_data(
        sides[0],
        sides[1],
        evaluator.fingers.nominal,
        holes=marks,
        title=f"{design.family} fingers with the part at its grasp pose",
    )
    grasp_png = plots.figure_png_bytes(grasp_picture.plot_grasp_picture(picture))
    return grasp_png, plots.figure_png_bytes(figure)


def _hole_label(hole) -> str:
    """``hole 1 Ø5.5`` (``, counterbore Ø9.5`` if it has one) for the grasp picture."""
    label = f"{hole.label} Ø{hole.diameter * 1e3:.3g}"
    if hole.counterbore_diameter > 0:
        label += f", counterbore Ø{hole.counterbore_diameter * 1e3:.3g}"
    return label


def _index_rows(document: dict, weights: dict[str, float]) -> list[tuple[str, str, str, str]]:
    """The report's index table: S C A W R T V K, S's held grasps split into success and
    misaligned, and f."""
    rows = []
    for k, v in _ordered(document["indices"]):
        rows.append(
            (
                f"{k} {INDEX_LABELS[k]}",
                "n/a" if v is None else f"{v:.3f}",
                f"{weights[k]:g}",
                _interval_text(document["intervals"].get(k)),
            )
        )
        if k == "S":
            rows += [
                (f"  of which {status}", f"{document['fractions'][status]:.3f}", "", "")
                for status in ("success", "misaligned")
                if status in document.get("fractions", {})
            ]
    return rows + [("objective f", f"{document['objective']:.4f}", "", "")]


def _interval_text(interval) -> str:
    return f"[{interval[0]:.3f}, {interval[1]:.3f}]" if interval else ""


def _csv(rows: list[dict]) -> str:
    if not rows:
        return ""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


# ---------------------------------------------------------------------------------------
# The job


def rebuild_outputs(
    store_path: Path,
    run_id: str,
    task: Task,
    run_dir: Path | None = None,
    *,
    units: str = "mm",
    wall_time: float | None = None,
) -> list[Path]:
    """Rebuild a run's files from the store into its directory, or ``run_dir``: what
    ``gripopt report`` does (the trials come from the store; only the best design's
    reference trial is rendered again)."""
    from gripopt.evaluation.parallel import Executor

    with Store(store_path) as store, Executor(n_jobs=1) as executor:
        return write_outputs(
            store,
            run_id,
            task,
            Evaluator(task, executor),
            wall_time=wall_time,
            units=units,
            run_dir=run_dir,
        )


@dataclass(frozen=True, repr=False, kw_only=True)
class RunResult(JobResult, RunSummary):
    """One optimization run: the search's record (:class:`RunSummary`: its id, status,
    chosen point, counts, validation and files) with the task, the history and the
    run's notes; ``best``, ``objective`` and ``indices`` read the chosen point."""

    task: Task  #: the task searched (after overrides)
    history: tuple[dict, ...]  #: the rows of ``history.csv``, one per point
    store: Path  #: the output root holding ``gripopt.sqlite``
    units: str  #: unit of the finger STLs
    resume_command: str = ""  #: the command that continues an interrupted run
    ties: tuple[str, ...] = ()  #: the auto search's ties with the highest f, as sentences
    fallbacks: tuple[str, ...] = ()  #: a note on points simulated on a fallback collision model
    printability: tuple[str, ...] = ()  #: the written STLs' printability, then its problems

    @property
    def best(self) -> Design | None:
        """The best design (None for an interrupted run)."""
        point = self.best_point
        return None if point is None else self.task.design.with_values(point.values)

    @property
    def objective(self) -> float | None:
        """The best design's objective f on the search's trial set, in [0, 1]."""
        return None if self.best_point is None else self.best_point.objective

    @property
    def indices(self) -> dict:
        """The best design's indices S C A W R T V K (nan where not defined)."""
        return {} if self.best_point is None else dict(self.best_point.indices)

    @property
    def f(self) -> float | None:
        """The best design's objective f (same as ``objective``)."""
        return self.objective

    @property
    def is_completed(self) -> bool:
        """True when the run finished (not interrupted)."""
        return self.status == "completed"

    def summary(self) -> str:
        lines = [
            f"run {self.run_id}: {self.status}, {self.n_points} points, "
            f"{self.n_designs_simulated} designs simulated "
            f"({self.n_trials_simulated} trials), {self.n_designs_reused} taken from the store, "
            + (
                f"{self.n_designs_infeasible} not simulated (outside the SMS feasible set, "
                "not buildable or no room for the mount; history.csv says which), "
                if self.n_designs_infeasible
                else ""
            )
            + f"{self.wall_time:.1f} s"
        ]
        if not self.is_completed:
            return lines[0]
        lines.append(f"best: {self.best.describe()}  f = {self.objective:.4f}")
        lines.append(
            "indices: " + ", ".join(f"{k} {v:.3f}" for k, v in self.indices.items() if v == v)
        )
        lines += validation_lines(self.validation)
        lines += list(self.ties)
        lines += list(self.fallbacks)
        if self.stop_reason == "zero_objective":
            lines.append(
                "stopped early: the start and every design of the first batch (slice, "
                "simplex, population or screen) scored f = 0"
            )
        if self.stop_reason == "no_feasible_refinement":
            lines.append(
                "the refinement stopped with budget left: its last rounds around the best "
                "design found nothing feasible to simulate"
            )
        lines += [f"why f = 0: {reason}" for reason in self.zero_reasons]
        lines += list(self.printability)
        lines.append(f"results: {self.run_dir}/report.html")
        return "\n".join(lines)

    def tables(self) -> dict[str, list[dict]]:
        """``history``: every point (as ``history.csv``); ``validation``: the top designs
        on the search's and on a fresh trial set (design values in display units; the
        fresh figures None where no seed changes the set: factorial, sweep)."""
        rows = []
        for rank, row in enumerate((self.validation or {}).get("designs", ()), 1):
            entry = {"rank": rank}
            for name, value in row["values"].items():
                unit, size = display_unit(DESIGN_VARIABLES[name].dimension)
                entry[f"{name}_{unit}"] = value / size
            for key in ("f_search", "f_fresh", "S_fresh"):
                # None on a trial set no seed changes (factorial, sweep): no fresh set.
                low, high = row[f"{key}_interval"] or (None, None)
                entry.update({key: row[key], f"{key}_low": low, f"{key}_high": high})
            rows.append(entry)
        return {"history": [dict(row) for row in self.history], "validation": rows}

    def write(self, out) -> list[Path]:
        """Write the run directory's files (best fingers, ``gripper.urdf``, ``best.yaml``,
        ``history.csv``, ``trials.csv``, plots, ``report.html``) into ``out``, rebuilt
        from the store; returns their paths."""
        if not self.is_completed:
            raise JobError(
                f"run {self.run_id} was interrupted: it has no files yet; continue it with "
                f"{self.resume_command}"
            )
        out = check_writable(Path(out))
        return rebuild_outputs(
            self.store, self.run_id, self.task, out, units=self.units, wall_time=self.wall_time
        )


def optimize(
    task,
    *,
    method: str | None = None,
    out=None,
    resume: bool = False,
    units: str = "mm",
    overrides=(),
    engine: str | None = None,
    jobs: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    progress: Progress | None = None,
    on_point: Callable[[optimizers.Point, int], None] | None = None,
    on_leader: Callable[..., None] | None = None,
    on_trials: Callable[[int], None] | None = None,
) -> RunResult:
    """Search the free design variables of the task's finger family and write the run.

    Every evaluation goes through the store ``<out>/gripopt.sqlite``: a design evaluated
    before (in this run, an interrupted one or another run) is not simulated again. The
    run writes ``<out>/<task>/<run-id>/``: the best fingers (STL, URDF), ``best.yaml``,
    ``history.csv``, ``trials.csv``, plots and ``report.html``. The best designs are
    validated on a fresh trial set. A Ctrl-C (KeyboardInterrupt) during the search ends
    the run as "interrupted" (``resume=True`` continues it to the same result).

    Parameters
    ----------
    task : Task or path
        The task, or its YAML file; it needs at least one free design variable
        (``finger.d: {min: 0 mm, max: 10 mm}``).
    method : {"auto", "coordinate", "nelder-mead", "differential-evolution"}, optional
        The search method (default the task's ``optimizer.method``, itself ``"auto"``
        by default: docs/search.md).
    out : path, optional
        Output root holding the store and the run directories (default the task's
        output).
    resume : bool
        Continue the latest unfinished run of this task with the same settings.
    units : {"mm", "m"}
        Unit of the finger STLs (mm is what slicers read); the URDF stays in SI.
    overrides : sequence of str
        Task field overrides, e.g. ``["evaluation.n_trials=20", "gripper.max_force=5 N"]``.
    engine : {"pybullet", "mujoco"}, optional
        Physics engine of the trials (default the task's ``evaluation.engine``).
    jobs : int, optional
        Worker processes (default all cores; at most 4 per core).
    backend : {"loky", "dask"}
        Where the workers run; ``"dask"`` with ``scheduler``, e.g. ``"tcp://HOST:8786"``.
    scheduler : str, optional
        The Dask scheduler's address.
    progress : callable, optional
        ``progress("points", done, total)`` after each point of the history; ``total``
        is an upper bound of the points (a search may stop before it).
    on_point : callable, optional
        ``on_point(point, n_trials)`` with each new history point
        (:class:`~gripopt.search.optimizers.Point`: ``index``, ``stage``, ``values`` in
        m and rad, ``objective``, ``indices``) and the trials simulated so far; called
        before ``progress``.
    on_leader : callable, optional
        The auto search: ``on_leader(point, interval, trials_used, budget=budget)`` when
        a fidelity step of the race is decided and when the design is chosen: the
        leader, the bootstrap interval of its f, and the trials used of the budget.
    on_trials : callable, optional
        ``on_trials(n)`` as each chunk of ``n`` trials finishes (a batch of designs can
        take minutes: this is what shows it is moving).

    Returns
    -------
    RunResult
        The best design, its f and indices, the history, the validation, the counts and
        the files written (``status`` "interrupted" after a Ctrl-C: then no files).

    Examples
    --------
    >>> import gripopt
    >>> run = gripopt.optimize("tasks/magnet.yaml", method="coordinate", jobs=2,
    ...                        overrides=["evaluation.n_trials=10"], out="results")
    >>> run.best.describe(), run.f  # lengths in mm, angles in degrees; f in [0, 1]
    """
    from gripopt.task import Optimizer, declared_field, option_value

    option_value("--method", method, declared_field(Optimizer, "method"))
    check_units(units)
    given = task
    task = resolve_task(task, overrides, engine)
    root = Path(out) if out else task.output
    check_output_root(root)
    # The same settings, or the resumed run would not be this one (it resumes by them).
    source = given.source if isinstance(given, Task) else given
    resume_command = shlex.join(
        [
            "gripopt",
            "optimize",
            str(source),
            "--resume",
            *(["--out", str(out)] if out else []),
            *(["--method", method] if method else []),
            *(["--engine", engine] if engine else []),
            *(argument for override in overrides for argument in ("--set", override)),
        ]
    )
    with make_executor(jobs, backend, scheduler) as executor, Store(root) as store:
        evaluator = Evaluator(task, executor)
        total = 0
        if task.free:
            start = evaluator.fingers.stage1_design(task.design) or task.design
            warn_limits(evaluator, start)
            for warning in evaluator.fingers.stage1_bound_warnings():
                warn(warning)
            total = planned_evaluations(task, method or task.optimizer.method, start)
        counter = ProgressCounter(progress, "points", total)

        def point_seen(point: optimizers.Point) -> None:
            if on_point is not None:
                on_point(point, evaluator.n_trials_simulated)
            counter.update()

        summary = run_optimization(
            task,
            evaluator,
            store,
            root,
            method=method,
            resume=resume,
            units=units,
            on_point=point_seen,
            on_leader=on_leader,
            on_trials=on_trials,
        )
        history = tuple(run_history(store, summary.run_id, task))
        ties = tie_lines(
            (store.get_run(summary.run_id).get("best") or {}).get("ties") or [],
            store.run_points(summary.run_id),
            task,
        )
    return RunResult(
        **{field.name: getattr(summary, field.name) for field in dataclasses.fields(summary)},
        task=task,
        history=history,
        store=root,
        units=units,
        resume_command=resume_command,
        ties=tuple(ties),
        fallbacks=tuple(fallback_lines(list(history))),
        printability=print_sheet_lines(summary.run_dir / "fingers", task.gripper.min_wall)
        if summary.status == "completed"
        else (),
    )
