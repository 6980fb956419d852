"""The contact model: Hertz patch radius, torsional friction, the task's patch field."""

from __future__ import annotations

import math

import pytest

from gripopt.evaluation.contact import (
    contact_model,
    curvature_radius,
    effective_modulus,
    hertz_patch_radius,
    torsional_friction,
)
from gripopt.evaluation.evaluator import task_contact_model
from gripopt.geometry.part import part_model
from gripopt.task import TaskError, load_task
from tests.conftest import MAGNET


def test_hertz_radius_of_a_steel_ball_on_pa12_matches_a_hand_computation():
    # E* = 1 / ((1 - 0.4^2) / 1.7 GPa + (1 - 0.3^2) / 200 GPa) = 2.0053 GPa
    # a = (3 * 10 N * 7.5 mm / (4 * E*))^(1/3) = 0.30384 mm
    modulus = effective_modulus(1.7e9, 0.4, 200e9, 0.3)
    assert modulus == pytest.approx(1 / (0.84 / 1.7e9 + 0.91 / 200e9), rel=1e-12)
    assert modulus == pytest.approx(2.0053e9, rel=1e-4)
    assert hertz_patch_radius(10.0, 0.0075, modulus) == pytest.approx(0.30384e-3, rel=1e-4)


def test_a_rigid_part_leaves_the_finger_compliance_alone():
    assert effective_modulus(1.7e9, 0.4, math.inf, 0.3) == pytest.approx(1.7e9 / 0.84)
    with pytest.raises(ValueError, match="finite"):
        effective_modulus(math.inf, 0.4, math.inf, 0.3)


def test_patch_grows_with_the_cube_root_of_force_and_radius():
    base = hertz_patch_radius(10.0, 0.01, 2e9)
    assert hertz_patch_radius(80.0, 0.01, 2e9) == pytest.approx(2 * base)
    assert hertz_patch_radius(10.0, 0.08, 2e9) == pytest.approx(2 * base)
    assert hertz_patch_radius(0.0, 0.01, 2e9) == 0.0


def test_torsional_friction_of_a_uniformly_pressed_patch():
    # Each ring of radius r carries mu * p * 2 pi r dr at lever r: (2/3) mu N a.
    assert torsional_friction(0.5, 0.3e-3) == pytest.approx(0.1e-3)


def test_curvature_radius_of_primitives_and_meshes():
    assert curvature_radius("sphere", (0.008,), (0.016,) * 3) == 0.008
    assert curvature_radius("cylinder", (0.0075, 0.003), (0.015, 0.015, 0.003)) == 0.0075
    assert curvature_radius("box", (0.02, 0.01, 0.03), (0.02, 0.01, 0.03)) == 0.005
    assert curvature_radius("hulls", (), (0.04, 0.02, 0.03)) == 0.01


def test_a_stated_patch_radius_wins_over_the_estimate():
    stated = contact_model(0.5, 10.0, 1e-3, 0.0075, 1.7e9, 0.4, 200e9, 0.3)
    assert stated.patch_radius == 1e-3 and not stated.is_estimated
    assert stated.torsional_friction == pytest.approx(2 / 3 * 0.5 * 1e-3)
    estimated = contact_model(0.5, 10.0, None, 0.0075, 1.7e9, 0.4, 200e9, 0.3)
    assert estimated.is_estimated
    assert estimated.patch_radius == pytest.approx(0.30384e-3, rel=1e-4)


def test_the_magnet_task_gets_the_hertz_patch_of_its_disc():
    task = load_task(MAGNET)
    part = part_model(task.part.vertices, task.part.faces, task.object.mass, task.object.primitive)
    contact = task_contact_model(task, part, task.part.vertices)
    # 10 N on the Ø15 mm disc's rim (cylinder radius 7.5 mm), PA12 fingers, rigid-ish part.
    assert contact.patch_radius == pytest.approx(0.30384e-3, rel=1e-3)
    assert contact.torsional_friction == pytest.approx(0.10128e-3, rel=1e-3)


def test_contact_patch_radius_field_accepts_auto_or_a_length(write_task, magnet_document):
    magnet_document["object"]["contact_patch_radius"] = "0.5 mm"
    assert load_task(write_task(magnet_document)).object.contact_patch_radius == 0.5e-3
    magnet_document["object"]["contact_patch_radius"] = "auto"
    assert load_task(write_task(magnet_document)).object.contact_patch_radius is None
    for bad, message in (("auto mm", "or 'auto'"), ("-1 mm", "range"), ("3 N", "length")):
        magnet_document["object"]["contact_patch_radius"] = bad
        with pytest.raises(TaskError, match=message):
            load_task(write_task(magnet_document))
