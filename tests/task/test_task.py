"""Task files: SI conversion, the field table, and one clear error per bad input."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from gripopt.cli import main
from gripopt.common.units import UnitError, format_si_exact, to_si
from gripopt.task import DESIGN_VARIABLES, FAMILY_VARIABLES, TaskError, load_task
from tests.conftest import MAGNET


def test_exact_formatting_reads_back_bit_for_bit_and_stays_short_when_it_can():
    rng = np.random.default_rng(0)
    for dimension, high in (("length", 0.05), ("angle", math.pi), ("force", 100.0)):
        for value in rng.uniform(0.0, high, 2000):
            assert to_si(format_si_exact(value, dimension), dimension) == value
    assert format_si_exact(0.01, "length") == "10 mm"
    assert format_si_exact(math.radians(110), "angle") == "110 deg"
    assert format_si_exact(0.1 / 11 + 0.01, "length") == "19.090909090909093 mm"


def test_units_convert_to_si():
    assert to_si("1 mm", "length") == pytest.approx(1e-3)
    assert to_si("110 deg", "angle") == pytest.approx(math.radians(110))
    assert to_si("20 N", "force") == 20.0
    assert to_si("0.1 MPa", "pressure") == pytest.approx(1e5)
    assert to_si("20 g", "mass") == pytest.approx(0.02)
    assert to_si("7000 mm/min", "speed") == pytest.approx(7 / 60)
    assert to_si(0.5, "length") == 0.5
    with pytest.raises(UnitError, match="not a length unit"):
        to_si("3 N", "length")
    with pytest.raises(UnitError, match="cannot read"):
        to_si("three mm", "length")


def test_magnet_task_loads_in_si():
    task = load_task(MAGNET)
    assert task.name == "magnet"
    assert task.object.mass == pytest.approx(0.004)
    assert task.gripper.max_force == 10.0
    assert task.gripper.stroke == pytest.approx(0.024)
    assert task.design.family == "cutout"
    assert [b.name for b in task.free] == ["d", "w", "alpha1", "alpha2"]
    alpha = {b.name: b for b in task.free}["alpha2"]
    assert (alpha.lower, alpha.upper) == (0.0, pytest.approx(math.pi))
    assert task.uncertainty.bounds.z == pytest.approx(1e-3)
    assert task.uncertainty.bounds.Rx == pytest.approx(math.radians(5))
    # The disc mesh (mm) is scaled to metres once, here.
    extents = task.part.vertices.max(axis=0) - task.part.vertices.min(axis=0)
    np.testing.assert_allclose(extents, [0.015, 0.015, 0.003], rtol=1e-4)


def test_every_family_variable_is_declared_once():
    for variables in FAMILY_VARIABLES.values():
        assert set(variables) <= set(DESIGN_VARIABLES)
    for variable in DESIGN_VARIABLES.values():
        assert variable.lower <= variable.default <= variable.upper


def test_override_changes_a_field(magnet_document, write_task):
    path = write_task(magnet_document)
    task = load_task(path, ["gripper.max_force=5 N", "finger.d={min: 1 mm, max: 2 mm}"])
    assert task.gripper.max_force == 5.0
    bound = {b.name: b for b in task.free}["d"]
    assert (bound.lower, bound.upper) == (pytest.approx(1e-3), pytest.approx(2e-3))


def test_fixed_value_removes_a_free_variable(magnet_document, write_task):
    magnet_document["finger"]["d"] = "1 mm"
    task = load_task(write_task(magnet_document))
    assert "d" not in [b.name for b in task.free]
    assert task.design.d == pytest.approx(1e-3)


# -- bad input: exit code 2, the field path in the message, no traceback -----------------


def _run_export(capsys, tmp_path, task_path, *extra):
    code = main(["export", str(task_path), "--out", str(tmp_path / "out"), *extra])
    captured = capsys.readouterr()
    return code, captured.err


def _assert_clear_error(code, err, *fragments):
    assert code == 2
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, f"{fragment!r} not in {err!r}"


def test_missing_task_file(capsys, tmp_path):
    code, err = _run_export(capsys, tmp_path, tmp_path / "nope.yaml")
    _assert_clear_error(code, err, "nope.yaml", "not found")


def test_unreadable_task_file(capsys, tmp_path):
    directory = tmp_path / "adir.yaml"
    directory.mkdir()  # root can read any file; a directory is unreadable as a file for anyone
    code, err = _run_export(capsys, tmp_path, directory)
    _assert_clear_error(code, err, "adir.yaml", "is a directory")


def test_yaml_syntax_error_has_line_and_column(capsys, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("object:\n  mesh: a.stl\n  units: [mm\ngripper: {}\n")
    code, err = _run_export(capsys, tmp_path, path)
    _assert_clear_error(code, err, "bad.yaml", "YAML syntax error at line", "column")


def test_unknown_key_suggests_a_spelling(capsys, tmp_path, magnet_document, write_task):
    magnet_document["gripper"]["max_forse"] = "5 N"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "gripper.max_forse", "did you mean 'max_force'")


def test_unknown_design_key_suggests_a_spelling(capsys, tmp_path, magnet_document, write_task):
    magnet_document["finger"]["d"] = {"min": 0, "mx": 0.01}
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "finger.d.mx", "did you mean 'max'")


def test_wrong_type(capsys, tmp_path, magnet_document, write_task):
    magnet_document["evaluation"]["n_trials"] = "many"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "evaluation.n_trials", "must be an integer")


def test_wrong_unit(capsys, tmp_path, magnet_document, write_task):
    magnet_document["gripper"]["stroke"] = "20 N"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "gripper.stroke", "not a length unit", "'mm'")


def test_value_out_of_bounds_names_the_range(capsys, tmp_path, magnet_document, write_task):
    magnet_document["gripper"]["max_force"] = "-5 N"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "gripper.max_force", "range [0 N, 10000 N]", "got -5 N")


def test_design_value_out_of_bounds(capsys, tmp_path, magnet_document, write_task):
    magnet_document["finger"]["alpha1"] = {"min": "0 deg", "max": "200 deg"}
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "finger.alpha1.max", "range [0 deg, 180 deg]")


def test_min_greater_than_max(capsys, tmp_path, magnet_document, write_task):
    magnet_document["finger"]["w"] = {"min": "5 mm", "max": "2 mm"}
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "finger.w", "min (5 mm) is greater than max (2 mm)")


def test_variable_of_another_family(capsys, tmp_path, magnet_document, write_task):
    magnet_document["finger"]["t"] = "2 mm"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "finger.t", "not a variable of the 'cutout' finger family")


def test_missing_mesh(capsys, tmp_path, magnet_document, write_task):
    magnet_document["object"]["mesh"] = "meshes/missing.stl"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "object.mesh", "missing.stl", "does not exist")


def test_an_open_mesh_is_repaired_with_a_note(capsys, tmp_path, magnet_document, write_task):
    box = trimesh.creation.box((10, 10, 10))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])  # two triangles missing
    open_box.export(tmp_path / "meshes" / "open.stl")
    magnet_document["object"]["mesh"] = "meshes/open.stl"
    magnet_document["object"]["primitive"] = "none"
    path = write_task(magnet_document)
    task = load_task(path)
    assert task.part.vertices.shape == (9, 3)  # the box's 8 corners and the hole's centre
    mesh = trimesh.Trimesh(task.part.vertices, task.part.faces)
    assert mesh.is_volume and mesh.volume == pytest.approx(1e-6, rel=1e-9)
    [note] = task.notes
    assert note.startswith("object.mesh: mesh ")
    assert (
        "open.stl' was not a closed volume (mesh is not watertight); repaired: 1 hole "
        "filled (4 open edges); volume 1 cm³ (before the repair: 1 cm³, +0.0 %)" in note
    )
    code, err = _run_export(capsys, tmp_path, path)
    assert code == 0 and note in err


def test_a_mesh_no_repair_closes_says_how_to_fix_it(capsys, tmp_path, magnet_document, write_task):
    # an L of two boxes, one side of it gone and a face of the rest flipped: the holes
    # close, the winding stays inconsistent, and the hull is 1.5 times the volume
    shape = trimesh.util.concatenate(
        [
            trimesh.creation.box(
                (30, 10, 10), trimesh.transformations.translation_matrix((0, 0, 0))
            ),
            trimesh.creation.box(
                (10, 10, 20), trimesh.transformations.translation_matrix((10, 0, 15))
            ),
        ]
    )
    faces = shape.faces[2:].copy()
    faces[5] = faces[5, ::-1]
    trimesh.Trimesh(shape.vertices, faces).export(tmp_path / "meshes" / "broken.stl")
    magnet_document["object"]["mesh"] = "meshes/broken.stl"
    magnet_document["object"]["primitive"] = "none"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(
        code,
        err,
        "object.mesh",
        "broken.stl",
        "could not be repaired",
        "export it as a watertight solid",
        "close its holes",
    )


def test_the_open_mug_of_pybullet_data_is_repaired(capsys, tmp_path, magnet_document, write_task):
    """pybullet's mug.obj, centred, 40 mm across and written as an STL in mm, as a user
    would bring it: open (24 edges), it loads with a note of the repair."""
    import pybullet_data  # ships with pybullet, a core dependency: never skipped

    mug = trimesh.load(Path(pybullet_data.getDataPath()) / "objects" / "mug.obj", force="mesh")
    mug.apply_translation(-mug.bounds.mean(axis=0))
    mug.apply_scale(40.0 / mug.extents.max())
    mug.export(tmp_path / "meshes" / "mug.stl")
    assert not trimesh.load(tmp_path / "meshes" / "mug.stl").is_watertight
    magnet_document["object"].update(mesh="meshes/mug.stl", primitive="none", mass="60 g")
    magnet_document["gripper"]["stroke"] = "60 mm"
    [note] = load_task(write_task(magnet_document)).notes
    assert "mug.stl' was not a closed volume" in note and "2 holes filled (24 open edges)" in note
    volume = float(note.split("; volume ")[1].split(" cm³")[0])
    assert 7 < volume < 9  # cm³: the mug's wall, not its hull (about 24 cm³)


def test_mesh_in_the_wrong_units(capsys, tmp_path, magnet_document, write_task):
    magnet_document["object"]["units"] = "m"  # the file is in mm: 15 m across
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(
        code,
        err,
        "object.mesh",
        "outside 1 mm – 1 m",
        "is the file in mm but declared (or taken by default) as m?",
    )


def test_mesh_too_small_suggests_metres(capsys, tmp_path, magnet_document, write_task):
    trimesh.creation.box((0.01, 0.01, 0.01)).export(tmp_path / "meshes" / "cube_m.stl")
    magnet_document["object"]["mesh"] = "meshes/cube_m.stl"
    magnet_document["object"]["primitive"] = "box"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(
        code, err, "object.mesh", "is the file in m but declared as mm?", "(object.units: m)"
    )


def test_negative_weight(capsys, tmp_path, magnet_document, write_task):
    magnet_document["objective"]["weights"]["A"] = -1
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "objective.weights.A", "range [0")


def test_all_weights_zero(capsys, tmp_path, magnet_document, write_task):
    magnet_document["objective"]["weights"] = {k: 0 for k in "SCAWRTVK"}
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "objective.weights", "all zero")


def test_override_with_a_bad_path(capsys, tmp_path):
    code, err = _run_export(capsys, tmp_path, MAGNET, "--set", "gripper.max_forc=5")
    _assert_clear_error(code, err, "gripper.max_forc", "did you mean 'max_force'")


def test_override_into_a_non_section(capsys, tmp_path):
    code, err = _run_export(capsys, tmp_path, MAGNET, "--set", "name.x=5")
    _assert_clear_error(code, err, "name.x")


def test_override_is_validated_like_the_file(capsys, tmp_path):
    code, err = _run_export(capsys, tmp_path, MAGNET, "--set", "gripper.max_force=-1 N")
    _assert_clear_error(code, err, "gripper.max_force", "range")


def test_primitive_that_does_not_fit(capsys, tmp_path, magnet_document, write_task):
    magnet_document["object"]["primitive"] = "sphere"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "object.primitive", "does not fit")


def test_load_task_raises_task_error_for_library_users(tmp_path):
    with pytest.raises(TaskError, match="not found"):
        load_task(tmp_path / "missing.yaml")


def test_console_script_reports_without_traceback(tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "gripopt.cli",
            "export",
            str(tmp_path / "x.yaml"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert "not found" in result.stderr
    # --debug shows the traceback for the same error.
    debug = subprocess.run(
        [
            sys.executable,
            "-m",
            "gripopt.cli",
            "--debug",
            "export",
            str(tmp_path / "x.yaml"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert debug.returncode == 2
    assert "Traceback" in debug.stderr


def test_a_cutout_off_the_finger_is_a_task_error_naming_the_finger_ends():
    """The finger spans z from -tcp_offset (base) to finger_length - tcp_offset (tip)."""
    with pytest.raises(
        TaskError,
        match=r"finger.cut_position \(30 mm\) must lie on the finger, "
        r"between -75 mm .* and 25 mm",
    ):
        load_task(MAGNET, ["finger.cut_position=30 mm"])
    assert load_task(MAGNET, ["finger.cut_position=25 mm"]).finger.cut_position == 0.025


def test_a_urdf_part_runs_evaluate_end_to_end(capsys, tmp_path, magnet_document, write_task):
    """``object.mesh`` may name a URDF: its collision mesh, with its scale, read as
    ``gripopt plan`` reads it. The magnet's STL (mm) through a URDF with scale 0.001 is
    the same part as the STL itself."""
    (tmp_path / "magnet.urdf").write_text(
        '<robot name="magnet"><link name="part"><collision><geometry>'
        '<mesh filename="meshes/magnet.stl" scale="0.001 0.001 0.001"/>'
        "</geometry></collision></link></robot>"
    )
    magnet_document["object"].update(mesh="magnet.urdf", units="m")
    path = write_task(magnet_document)
    by_urdf, by_stl = load_task(path), load_task(MAGNET)
    np.testing.assert_allclose(by_urdf.part.vertices, by_stl.part.vertices, rtol=1e-12)
    assert main(["evaluate", str(path), "--trials", "1", "--jobs", "1"]) == 0
    assert "outcomes: success" in capsys.readouterr().out
    # in mm it is a mistake; a URDF whose mesh is missing names it
    magnet_document["object"]["units"] = "mm"
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "object.mesh", "is a URDF, which is in metres")
    (tmp_path / "broken.urdf").write_text(
        '<robot name="b"><link name="p"><collision><geometry><mesh filename="gone.stl"/>'
        "</geometry></collision></link></robot>"
    )
    magnet_document["object"].update(mesh="broken.urdf", units="m")
    code, err = _run_export(capsys, tmp_path, write_task(magnet_document))
    _assert_clear_error(code, err, "object.mesh", "gone.stl", "does not exist")
