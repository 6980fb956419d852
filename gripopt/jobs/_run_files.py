"""The files of a run directory, (re)built from the store: ``best.yaml``,
``history.csv``, ``trials.csv``, the best fingers, the plots and ``report.html``
(:func:`write_outputs`). The ``optimize`` job writes them when its search completes and
``gripopt report RUN_DIR`` rebuilds them (:func:`rebuild_outputs`): a run directory is a
view of the store, never the only copy of a result (docs/decisions.md).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.common.units import display_unit, format_si, format_si_exact
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.finger_files import PRINT_SHEET
from gripopt.evaluation.quality import INDEX_LABELS
from gripopt.evaluation.records import NOT_RECORDED, trials_csv
from gripopt.geometry.finger import FingerGeometry, fallback_description
from gripopt.jobs._base import STL_UNIT_NAMES
from gripopt.search import race
from gripopt.search.run import _ordered
from gripopt.search.store import Store
from gripopt.task import DESIGN_VARIABLES, STAGE1_FAMILIES, Design, Task, to_yaml

RESOLVED_TASK = "task.resolved.yaml"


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
