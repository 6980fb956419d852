"""The finger alone, cut through its middle, its design variables labelled."""

import math

import numpy as np
import pytest
from matplotlib.axes import Axes

from gripopt.geometry.finger import cutout_finger
from gripopt.report.finger_figure import finger_section_data, plot_finger_section, slot_of

D, W = 0.004, 0.002


@pytest.fixture(scope="module")
def section():
    finger = cutout_finger(D, W, math.radians(90), math.radians(60))
    return finger_section_data(
        {"finger": finger.left},
        ("d=4mm", "w=2mm"),
        slot_of({"d": D, "w": W}, "cutout", 0.0),
        "cutout",
    )


def test_the_section_is_the_fingers_outline_at_mid_width(section):
    points = section.segments["finger"].reshape(-1, 2)
    # the default 20 mm thick finger, face at x = 0; the slot bottom d deep at the TCP
    assert points[:, 0].min() == pytest.approx(-20.0)
    assert points[:, 0].max() == pytest.approx(0.0, abs=1e-9)
    # the inner side: the face at x = 0 and, at the TCP, the slot bottom d deep
    at_cut = points[np.abs(points[:, 1]) <= W * 1e3 / 2 + 1e-9]
    assert at_cut[:, 0].max() == pytest.approx(-D * 1e3)
    near_the_slot = points[np.abs(points[:, 1]) < 10.0]  # the ends are at -75 and 25 mm
    assert near_the_slot[near_the_slot[:, 0] > -19.0][:, 0].min() == pytest.approx(-D * 1e3)
    assert section.slot == pytest.approx((4.0, 2.0, 0.0))


def test_only_a_cutout_slot_is_dimensioned():
    assert slot_of({"d": 0.0, "w": W}, "cutout", 0.0) is None
    assert slot_of({"B": 0.02, "t": 0.005}, "sms", 0.0) is None


def test_the_plot_labels_every_design_variable(section):
    ax = plot_finger_section(section)
    assert isinstance(ax, Axes)
    texts = " ".join(t.get_text() for t in ax.texts)
    assert "d=4mm" in texts and "w=2mm" in texts
    assert {"d", "w"} <= {t.get_text() for t in ax.texts}
