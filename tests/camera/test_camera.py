"""Camera measurement on synthetic photographs whose poses are known exactly."""

import math
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

import gripopt
from gripopt.camera import synthetic
from gripopt.camera.calibration import CameraModel, charuco_board, find_charuco, read_camera
from gripopt.camera.measure import Tolerances, classify
from gripopt.camera.pose import MarkerTarget, marker_pose, silhouette_pose
from gripopt.cli import main
from gripopt.evidence.real_trials import read_real_trials

DATA = Path(__file__).resolve().parents[1] / "data" / "camera"
ROOT = Path(__file__).resolve().parents[2]

# A 1280 × 960 camera with a lens of about 60° horizontal field and barrel distortion.
CAMERA_MATRIX = np.array([[1100.0, 0.0, 645.0], [0.0, 1100.0, 478.0], [0.0, 0.0, 1.0]])
DISTORTION = np.array([-0.12, 0.05, 0.0005, -0.0003, 0.0])
SIZE = (1280, 960)
CAMERA = CameraModel(SIZE, CAMERA_MATRIX, DISTORTION, 0.0, source="test camera")


def _photograph(planes, rng, **kwargs):
    return synthetic.render(CAMERA_MATRIX, DISTORTION, SIZE, planes, rng=rng, **kwargs)


def _relative_pose_errors(estimates, truths):
    """Errors (mm, deg) of each pose relative to the first, against the true relative poses."""
    errors = []
    for estimate, truth in zip(estimates[1:], truths[1:]):
        measured = np.linalg.inv(estimates[0]) @ estimate
        true = np.linalg.inv(truths[0]) @ truth
        difference = np.linalg.inv(true) @ measured
        errors.append(
            (
                1e3 * np.linalg.norm(difference[:3, 3]),
                math.degrees(Rotation.from_matrix(difference[:3, :3]).magnitude()),
            )
        )
    return np.array(errors)


def _write(path, image):
    cv2.imwrite(str(path), image, [cv2.IMWRITE_JPEG_QUALITY, 92])
    return str(path)


@pytest.fixture(scope="module")
def calibration_photographs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("calibration")
    rng = np.random.default_rng(3)
    board = synthetic.chessboard_texture((9, 6), 0.025)
    paths = []
    for view in range(10):
        pose = synthetic.look_at_pose(
            rng.uniform(0.45, 0.6),
            (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)),
            rng.uniform(-0.3, 0.3),
            (rng.uniform(-0.06, 0.06), rng.uniform(-0.04, 0.04)),
        )
        lighting = synthetic.Nuisances(light_gradient=rng.uniform(0.1, 0.5), light_angle=view)
        image = _photograph([(board, pose)], rng, background=150, nuisances=lighting)
        paths.append(_write(folder / f"view{view}.jpg", image))
    return paths


def test_calibration_recovers_the_focal_length_within_1_percent(calibration_photographs):
    camera = gripopt.calibrate(calibration_photographs, board="9x6", square="25 mm")
    relative = np.abs(np.array(camera.focal_length) / CAMERA_MATRIX[0, 0] - 1.0)
    print(  # noqa: T201 -- the figures quoted in docs/real_trials.md (pytest -s)
        f"\ncalibration: focal length error {100 * relative.max():.3f} % "
        f"(fx {camera.focal_length[0]:.2f}, fy {camera.focal_length[1]:.2f} px, true 1100), "
        f"reprojection error {camera.reprojection_error:.3f} px"
    )
    assert relative.max() < 0.01
    assert np.allclose(camera.camera_matrix[:2, 2], CAMERA_MATRIX[:2, 2], atol=3.0)
    assert camera.reprojection_error < 0.2
    assert len(camera.views) == 10 and camera.skipped == ()


def test_charuco_calibration_recovers_the_focal_length_within_1_percent(tmp_path):
    rng = np.random.default_rng(4)
    board = synthetic.charuco_texture((9, 6), 0.025, 0.018, "4x4_50")
    model = charuco_board((9, 6), 0.025, 0.018, "4x4_50")
    paths, n_corners = [], []
    for view in range(8):
        # the first two views put part of the board out of the frame: ChArUco uses them
        offset = {0: (0.2, 0.0), 1: (0.0, 0.17)}.get(
            view, (rng.uniform(-0.08, 0.08), rng.uniform(-0.05, 0.05))
        )
        pose = synthetic.look_at_pose(
            rng.uniform(0.4, 0.55),
            (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)),
            rng.uniform(-0.3, 0.3),
            offset,
        )
        image = _photograph([(board, pose)], rng, background=150)
        paths.append(_write(tmp_path / f"view{view}.jpg", image))
        found = find_charuco(image, model)
        n_corners.append(0 if found is None else len(found[0]))
    assert min(n_corners[:2]) >= 6 and max(n_corners[:2]) < 54  # partial views
    camera = gripopt.calibrate(paths, board="9x6", square="25 mm", charuco="18 mm")
    relative = np.abs(np.array(camera.focal_length) / CAMERA_MATRIX[0, 0] - 1.0)
    print(  # noqa: T201 -- the figures quoted in docs/real_trials.md (pytest -s)
        f"\nChArUco calibration: focal length error {100 * relative.max():.3f} %, "
        f"reprojection error {camera.reprojection_error:.3f} px, {len(camera.views)} views"
    )
    assert relative.max() < 0.01
    assert len(camera.views) == 8


def test_the_camera_file_round_trips(calibration_photographs, tmp_path):
    camera = gripopt.calibrate(calibration_photographs[:6], board="9x6", square="25mm")
    camera.write(tmp_path / "camera.yaml")
    back = read_camera(tmp_path / "camera.yaml")
    assert np.allclose(back.camera_matrix, camera.camera_matrix)
    assert np.allclose(back.distortion, camera.distortion)
    assert back.image_size == SIZE and back.square == pytest.approx(0.025)
    assert back.reprojection_error == pytest.approx(camera.reprojection_error)


def _perturbed_poses(rng, distance, n=8):
    """A reference pose and n poses displaced by up to 3 mm and 6° from it."""
    reference = synthetic.look_at_pose(distance, (0.2, -0.15), 0.3, (0.01, -0.01))
    poses = [reference]
    for _ in range(n):
        displacement = np.eye(4)
        displacement[:3, :3] = Rotation.from_rotvec(rng.uniform(-0.06, 0.06, 3)).as_matrix()
        displacement[:3, 3] = rng.uniform(-0.003, 0.003, 3)
        poses.append(reference @ displacement)
    return poses


@pytest.mark.parametrize(
    ("label", "distance", "marker_length", "board"),
    [("one 20 mm marker", 0.18, 0.020, None), ("2x3 board of 15 mm markers", 0.25, 0.015, (2, 3))],
)
def test_marker_poses_come_back_within_0_3_mm_and_0_3_deg(label, distance, marker_length, board):
    rng = np.random.default_rng(5)
    target = MarkerTarget("4x4_50", marker_length, board, marker_length / 4)
    part = synthetic.marker_texture(
        "4x4_50", marker_length, (0.05, 0.07), board=board, separation=marker_length / 4
    )
    truths = _perturbed_poses(rng, distance)
    estimates = []
    for truth in truths:
        image = _photograph([(part, truth)], rng)
        estimate = marker_pose(image, CAMERA, target)
        assert estimate is not None
        estimates.append(estimate.pose)
    errors = _relative_pose_errors(estimates, truths)
    print(  # noqa: T201 -- the figures quoted in docs/real_trials.md (pytest -s)
        f"\n{label} at {distance * 1e3:.0f} mm: largest error {errors[:, 0].max():.3f} mm, "
        f"{errors[:, 1].max():.3f} deg over {len(errors)} poses"
    )
    assert errors[:, 0].max() < 0.3
    assert errors[:, 1].max() < 0.3


def test_silhouette_comes_back_within_0_5_mm_and_0_5_deg():
    rng = np.random.default_rng(8)
    distance = 0.25
    part = synthetic.plain_texture((0.04, 0.025), 40)
    table = synthetic.plain_texture((0.4, 0.3), 200, px_per_m=2000.0)
    table_pose = synthetic.look_at_pose(distance + 0.003)
    errors = []
    reference = None
    for _ in range(8):
        xy = rng.uniform(-0.02, 0.02, 2)
        angle = rng.uniform(-0.5, 0.5)
        pose = synthetic.look_at_pose(distance, in_plane=angle, offset=tuple(xy))
        image = _photograph([(table, table_pose), (part, pose)], rng, background=200)
        found = silhouette_pose(image, CAMERA, distance)
        assert found is not None
        # the offset is along camera x and y; the long side turns by -angle (image y is down)
        measured = (found.position, found.angle)
        truth = (np.array(xy), -angle % math.pi)
        if reference is None:
            reference = (measured, truth)
            continue
        shift = (measured[0] - reference[0][0]) - (truth[0] - reference[1][0])
        turn = (measured[1] - reference[0][1]) - (truth[1] - reference[1][1])
        turn = (turn + math.pi / 2) % math.pi - math.pi / 2
        errors.append((1e3 * np.linalg.norm(shift), abs(math.degrees(turn))))
        assert found.size[0] == pytest.approx(0.04, abs=5e-4)
        assert found.size[1] == pytest.approx(0.025, abs=5e-4)
    errors = np.array(errors)
    print(  # noqa: T201 -- the figures quoted in docs/real_trials.md (pytest -s)
        f"\nsilhouette at {distance * 1e3:.0f} mm: largest error {errors[:, 0].max():.3f} mm, "
        f"{errors[:, 1].max():.3f} deg over {len(errors)} poses"
    )
    assert errors[:, 0].max() < 0.5
    assert errors[:, 1].max() < 0.5


def test_classify_follows_the_simulation_rules():
    tolerances = Tolerances(1e-3, math.radians(5), 0.01, "test")
    assert classify(0.5e-3, math.radians(2), 0.001, tolerances) == "success"
    assert classify(1.5e-3, math.radians(2), 0.001, tolerances) == "misaligned"
    assert classify(0.5e-3, math.radians(6), 0.001, tolerances) == "misaligned"
    assert classify(0.5e-3, math.radians(2), 0.011, tolerances) == "failure"


# ----------------------------------------------------------------- the bundled example


@pytest.fixture
def bundled(tmp_path):
    """The bundled photographs in a writable folder with its trials file."""
    shutil.copytree(DATA, tmp_path / "camera")
    trials = tmp_path / "camera" / "trials" / "trials.yaml"
    document = yaml.safe_load(trials.read_text())
    document["task"] = str(ROOT / "tasks" / "magnet.yaml")
    trials.write_text(yaml.safe_dump(document, sort_keys=False))
    return tmp_path / "camera"


def test_the_bundled_photographs_are_small():
    total = sum(p.stat().st_size for p in DATA.rglob("*.jpg"))
    assert total < 1_000_000


def test_calibrate_measure_compare_end_to_end(bundled, tmp_path, capsys):
    camera = tmp_path / "camera.yaml"
    calibration = sorted(str(p) for p in (bundled / "calibration").glob("*.jpg"))
    assert (
        main(
            ["calibrate", *calibration, "--board", "9x6", "--square", "25mm", "--out", str(camera)]
        )
        == 0
    )
    fx, fy = read_camera(camera).focal_length
    assert fx == pytest.approx(900.0, rel=0.01) and fy == pytest.approx(900.0, rel=0.01)
    csv_path = tmp_path / "real_trials.csv"
    code = main(
        [
            "measure",
            "--camera",
            str(camera),
            "--marker",
            "10mm",
            "--trials",
            str(bundled / "trials" / "trials.yaml"),
            "--out",
            str(csv_path),
        ]
    )
    assert code == 0, capsys.readouterr().err
    real = read_real_trials(csv_path)
    assert list(real.outcomes) == ["success", "misaligned", "failure", "failure"]
    assert list(real.axes) == ["y", "y", "y", "Rz"]
    assert np.allclose(real.offsets, [0.5e-3, 1e-3, 2e-3, math.radians(10)])
    truth = yaml.safe_load((bundled / "trials" / "truth.yaml").read_text())["trials"]
    for row, trial_id in enumerate((1, 2, 3)):
        for column, key in (
            ("rotation_error_close", "after_close"),
            ("rotation_error_motion", "after_motion"),
        ):
            measured = getattr(real, column)[row]
            # a 10 mm marker 90 px wide: tilt to about a degree (docs/real_trials.md)
            assert measured == pytest.approx(truth[trial_id][key]["rotation_error"], abs=0.03)
    assert math.isnan(real.rotation_error_motion[3])
    assert "dropped during the lift" in real.notes[3]
    out = tmp_path / "compare"
    code = main(
        [
            "compare",
            str(ROOT / "tasks" / "magnet.yaml"),
            "--real",
            str(csv_path),
            "--out",
            str(out),
            "--store",
            str(tmp_path / "store"),
            "--jobs",
            "1",
            "--set",
            "evaluation.n_trials=1",
        ]
    )
    assert code == 0, capsys.readouterr().err
    assert (out / "report.html").is_file() and (out / "plots" / "raw.png").is_file()


def test_measure_python_function_matches_the_csv(bundled, tmp_path):
    calibration = sorted((bundled / "calibration").glob("*.jpg"))
    camera = gripopt.calibrate(calibration, board="9x6", square="25 mm")
    result = gripopt.measure(bundled / "trials" / "trials.yaml", camera, marker="10 mm")
    assert [t.outcome for t in result.trials] == ["success", "misaligned", "failure", "failure"]
    truth = yaml.safe_load((bundled / "trials" / "truth.yaml").read_text())["trials"]
    for trial, trial_id in zip(result.trials, (1, 2, 3)):
        assert trial.position_error_close == pytest.approx(
            truth[trial_id]["after_close"]["position_error"], abs=0.3e-3
        )
    result.write(tmp_path / "out.csv")
    assert len(read_real_trials(tmp_path / "out.csv")) == 4


def _camera_file(bundled, tmp_path):
    calibration = sorted((bundled / "calibration").glob("*.jpg"))
    path = tmp_path / "camera.yaml"
    gripopt.calibrate(calibration, board="9x6", square="25 mm").write(path)
    return path


def _measure(camera, trials, out, *extra):
    return main(
        [
            "measure",
            "--camera",
            str(camera),
            "--marker",
            "10mm",
            "--trials",
            str(trials),
            "--out",
            str(out),
            *extra,
        ]
    )


def test_a_trial_without_marker_is_written_with_its_outcome_left_empty(bundled, tmp_path, capsys):
    camera = _camera_file(bundled, tmp_path)
    blank = np.full((600, 800), 90, np.uint8)
    cv2.imwrite(str(bundled / "trials" / "trial2_motion.jpg"), blank)
    out = tmp_path / "real.csv"
    assert _measure(camera, bundled / "trials" / "trials.yaml", out) == 2
    err = capsys.readouterr().err
    assert "trial 2" in err and "trial2_motion.jpg" in err and "Traceback" not in err
    text = out.read_text()
    row = next(line for line in text.splitlines() if line.startswith("2,"))
    assert row.split(",")[4] == ""  # outcome left for the user, never guessed
    assert "trial2_motion.jpg" in row
    # compare refuses it until the user fills the outcome in, naming the line
    with pytest.raises(Exception, match="column 'outcome'"):
        read_real_trials(out)


def _bad(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err
    return err


def test_bad_inputs_exit_2_and_name_the_file(bundled, tmp_path, capsys):
    camera = _camera_file(bundled, tmp_path)
    trials = bundled / "trials" / "trials.yaml"
    out = tmp_path / "real.csv"
    # the wrong dictionary: no marker in the reference, and a hint
    err = _bad(
        capsys,
        [
            "measure",
            "--camera",
            str(camera),
            "--marker",
            "10mm",
            "--dictionary",
            "5x5_100",
            "--trials",
            str(trials),
            "--out",
            str(out),
        ],
    )
    assert "reference.jpg" in err and "4x4_50" in err and "--dictionary" in err
    # an unreadable photograph
    (bundled / "trials" / "reference.jpg").write_bytes(b"not a jpeg")
    err = _bad(
        capsys,
        [
            "measure",
            "--camera",
            str(camera),
            "--marker",
            "10mm",
            "--trials",
            str(trials),
            "--out",
            str(out),
        ],
    )
    assert "reference.jpg" in err and "not an image" in err
    # no marker at all in the reference
    cv2.imwrite(str(bundled / "trials" / "reference.jpg"), np.full((600, 800), 90, np.uint8))
    err = _bad(
        capsys,
        [
            "measure",
            "--camera",
            str(camera),
            "--marker",
            "10mm",
            "--trials",
            str(trials),
            "--out",
            str(out),
        ],
    )
    assert "reference.jpg" in err and "no 4x4_50 marker id 7 found" in err
    # a photograph of another resolution than the camera's
    cv2.imwrite(str(bundled / "trials" / "reference.jpg"), np.full((480, 640), 90, np.uint8))
    err = _bad(
        capsys,
        [
            "measure",
            "--camera",
            str(camera),
            "--marker",
            "10mm",
            "--trials",
            str(trials),
            "--out",
            str(out),
        ],
    )
    assert "reference.jpg" in err and "640×480" in err and "800×600" in err
    assert not out.exists()  # nothing half-written
    # a camera file that is not one
    broken = tmp_path / "broken.yaml"
    broken.write_text("image_size: [800]\n")
    err = _bad(
        capsys,
        [
            "measure",
            "--camera",
            str(broken),
            "--marker",
            "10mm",
            "--trials",
            str(trials),
            "--out",
            str(out),
        ],
    )
    assert "broken.yaml" in err and "image_size" in err
    # bad options, each named
    for option, value, expected in (
        ("--board", "2y3", "--board must be COLUMNSxROWS"),
        ("--method", "laser", "--method must be one of marker, silhouette"),
        ("--marker", "0mm", "--marker must be a length > 0"),
        ("--dictionary", "4x4_51", "--dictionary must be one of"),
    ):
        argv = ["measure", "--camera", str(camera), "--trials", str(trials), "--out", str(out)]
        err = _bad(capsys, [*argv, option, value])
        assert expected in err, err
    # a trials file with a bad axis
    bad_trials = bundled / "trials" / "bad.yaml"
    document = yaml.safe_load(trials.read_text())
    document["trials"][0]["axis"] = "Rw"
    bad_trials.write_text(yaml.safe_dump(document))
    err = _bad(
        capsys, ["measure", "--camera", str(camera), "--trials", str(bad_trials), "--out", str(out)]
    )
    assert "bad.yaml" in err and "trials[0].axis" in err and "Rw" in err


def test_calibration_bad_inputs_exit_2_and_name_the_file(bundled, tmp_path, capsys):
    views = sorted(str(p) for p in (bundled / "calibration").glob("*.jpg"))
    out = tmp_path / "camera.yaml"
    # too few views: the board is in 3 photographs only
    blank = tmp_path / "blank.jpg"
    cv2.imwrite(str(blank), np.full((600, 800), 128, np.uint8))
    err = _bad(capsys, ["calibrate", *views[:3], str(blank), "--out", str(out)])
    assert "3 of 4" in err and "blank.jpg" in err
    # inconsistent sizes
    small = tmp_path / "small.jpg"
    cv2.imwrite(str(small), np.full((480, 640), 128, np.uint8))
    err = _bad(capsys, ["calibrate", *views, str(small), "--out", str(out)])
    assert "small.jpg" in err and "640×480" in err
    # an unreadable image
    text = tmp_path / "notes.jpg"
    text.write_text("hello")
    err = _bad(capsys, ["calibrate", *views, str(text), "--out", str(out)])
    assert "notes.jpg" in err
    assert not out.exists()
    # one photograph without the board is left out and named
    assert main(["calibrate", *views, str(blank), "--out", str(out)]) == 0
    assert "blank.jpg" in capsys.readouterr().err
    assert read_camera(out).skipped == (str(blank),)


def test_measure_silhouette_method_end_to_end(tmp_path):
    rng = np.random.default_rng(11)
    distance = 0.25
    part = synthetic.plain_texture((0.04, 0.025), 40)
    table = synthetic.plain_texture((0.4, 0.3), 200, px_per_m=2000.0)
    table_pose = synthetic.look_at_pose(distance + 0.003)
    placements = {  # in-plane offset (m) and angle (rad) of the part
        "reference.jpg": ((0.0, 0.0), 0.2),
        "close.jpg": ((0.0008, -0.0004), 0.2 + math.radians(3.0)),
        "motion.jpg": ((0.0009, -0.0004), 0.2 + math.radians(7.0)),
    }
    for name, (xy, angle) in placements.items():
        pose = synthetic.look_at_pose(distance, in_plane=angle, offset=xy)
        _write(tmp_path / name, _photograph([(table, table_pose), (part, pose)], rng))
    trials = tmp_path / "trials.yaml"
    trials.write_text(
        "reference: reference.jpg\nplane_distance: 250 mm\n"
        "trials:\n  - {axis: Rz, offset: 3 deg, after_close: close.jpg, after_motion: motion.jpg}\n"
    )
    result = gripopt.measure(trials, CAMERA, method="silhouette")
    (trial,) = result.trials
    assert trial.position_error_close == pytest.approx(math.hypot(0.8e-3, 0.4e-3), abs=0.5e-3)
    assert math.degrees(trial.rotation_error_close) == pytest.approx(3.0, abs=0.5)
    assert math.degrees(trial.rotation_error_motion) == pytest.approx(7.0, abs=0.5)
    assert trial.outcome == "misaligned"  # 7° > the default 5° tolerance
    assert "3-DoF" in result.target


def test_the_bundled_photographs_come_from_their_script(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_images", DATA / "make_images.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    script.main(tmp_path)
    made = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    bundled = sorted(
        p.relative_to(DATA) for p in DATA.rglob("*") if p.is_file() and p.suffix != ".py"
    )
    assert made == bundled
    for name in made:
        if name.suffix == ".jpg":
            # the same pixels (a JPEG library of another build may round differently)
            new = cv2.imread(str(tmp_path / name), cv2.IMREAD_GRAYSCALE).astype(int)
            old = cv2.imread(str(DATA / name), cv2.IMREAD_GRAYSCALE).astype(int)
            assert np.abs(new - old).max() <= 2, name
        else:
            # the same comments and structure; numbers to the last few bits (another CPU's
            # or numpy build's square roots may differ in the last one)
            new, old = (path.read_text() for path in (tmp_path / name, DATA / name))
            assert _comments(new) == _comments(old), name
            assert _numbers_close(yaml.safe_load(new), yaml.safe_load(old)), name


def _comments(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.lstrip().startswith("#")]


def _numbers_close(new, old) -> bool:
    if isinstance(old, dict):
        return (
            isinstance(new, dict)
            and new.keys() == old.keys()
            and all(_numbers_close(new[key], old[key]) for key in old)
        )
    if isinstance(old, list):
        return (
            isinstance(new, list)
            and len(new) == len(old)
            and all(_numbers_close(a, b) for a, b in zip(new, old))
        )
    if isinstance(old, float) and not isinstance(new, bool):
        return isinstance(new, (int, float)) and new == pytest.approx(old, rel=1e-12, abs=0)
    return new == old
