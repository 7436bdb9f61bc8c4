"""The figure checker: each rule flags a figure that breaks it and passes one that keeps it."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from inputshaping._figcheck import problems


@pytest.fixture
def fig():
    figure = plt.figure(figsize=(6.4, 4.2))
    yield figure
    plt.close(figure)


def _clean(ax):
    ax.plot([0, 1, 2], [0, 1, 4], label="curve")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position [m]")
    ax.set_title("A clean figure")


def test_a_clean_figure_passes(fig):
    ax = fig.add_subplot()
    _clean(ax)
    ax.legend(loc="upper left")
    ax.annotate("peak", (2, 4), xytext=(1.2, 3.0), arrowprops={"arrowstyle": "->"})
    fig.tight_layout()
    assert problems(fig) == []


def test_a_clean_3d_figure_passes(fig):
    ax = fig.add_subplot(projection="3d")
    x, y = np.meshgrid(np.linspace(0, 8, 9), np.linspace(0, 0.06, 7))
    ax.plot_surface(x, y, x * y)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("damping ratio [-]")
    ax.set_zlabel("V [%]")
    ax.set_title("A surface")
    assert problems(fig) == []


@pytest.mark.parametrize(("label", "ok"), [
    ("time [s]", True), ("damping ratio [-]", True), ("V [%]", True), ("time (s)", False),
    ("damping ratio", False), ("", False)])
def test_every_axis_names_its_unit_in_brackets(fig, label, ok):
    ax = fig.add_subplot()
    _clean(ax)
    ax.set_ylabel(label)
    found = problems(fig)
    assert (found == []) is ok, found
    if not ok:
        assert "y label" in found[0]


def test_a_3d_axes_needs_its_z_label(fig):
    ax = fig.add_subplot(projection="3d")
    ax.plot([0, 1], [0, 1], [0, 1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("no z label")
    assert any("no z label" in p for p in problems(fig))


def test_an_axis_without_numbers_needs_no_unit(fig):
    top, bottom = fig.subplots(2, 1, sharex=True)
    for ax in (top, bottom):
        ax.plot([0, 1], [2, 3])
        ax.set_ylabel("height [m]")
    top.tick_params(labelbottom=False)           # shared x: only the bottom panel's numbers
    bottom.set_xlabel("time [s]")
    top.set_title("two panels")
    fig.tight_layout()
    assert problems(fig) == []
    fig2, ax = plt.subplots()
    ax.bar(["ZV", "ZVD", "EI"], [1, 2, 3])       # categories: no unit to name
    ax.set_ylabel("duration [s]")
    ax.set_title("bars")
    assert problems(fig2) == []
    plt.close(fig2)


def test_overlapping_texts_are_flagged(fig):
    ax = fig.add_subplot()
    _clean(ax)
    ax.text(1.0, 2.0, "first note")
    ax.text(1.05, 2.0, "second note")
    found = problems(fig)
    assert any("annotation 'first note'" in p and "'second note'" in p for p in found), found


def test_crowded_tick_labels_are_flagged(fig):
    ax = fig.add_subplot()
    _clean(ax)
    ax.set_xticks(np.linspace(0, 2, 40))
    assert any("x tick label" in p and "overlaps" in p for p in problems(fig))


def test_a_legend_on_another_axes_is_flagged(fig):
    left, right = fig.subplots(1, 2)
    for ax in (left, right):
        _clean(ax)
    left.legend(["a long legend entry that reaches far"], loc="upper left",
                bbox_to_anchor=(0.5, 1.0))
    found = problems(fig)
    assert any("legend" in p and ("plotting area" in p or "wider" in p) for p in found), found


def test_a_legend_wider_than_its_axes_is_flagged(fig):
    ax = fig.add_subplot()
    _clean(ax)
    ax.legend(["an entry far, far longer than the axes is wide, so that it sticks out on "
               "both sides"], loc="upper center", bbox_to_anchor=(0.5, -0.2))
    assert any("wider than its axes" in p for p in problems(fig))


def test_titles_saying_the_same_are_flagged(fig):
    ax = fig.add_subplot()
    _clean(ax)
    ax.set_title("Fig. 5: surface of ZV")
    fig.suptitle("Fig. 5: surface of ZV (low)")
    assert any("titles say the same" in p for p in problems(fig))


def test_a_figure_without_title_is_flagged(fig):
    ax = fig.add_subplot()
    _clean(ax)
    ax.set_title("")
    assert problems(fig) == ["no title (neither a suptitle nor an axes title)"]


def test_turned_labels_are_measured_as_turned(fig):
    """A 3-D axis label is drawn turned along its axis: its upright box is not its extent."""
    from matplotlib.transforms import IdentityTransform

    ax = fig.add_subplot()
    _clean(ax)
    turned = ax.text(0.3, 2.5, "a long turned label here", rotation=35)
    fig.canvas.draw()
    extent = turned.get_window_extent()
    # in the empty upper-left corner of the turned label's bounding box
    small = ax.text(extent.x0 + 2, extent.y1 - 10, "x", fontsize=7, transform=IdentityTransform())
    fig.canvas.draw()
    inner = small.get_window_extent()
    assert extent.x0 < inner.x0 < inner.x1 < extent.x1
    assert extent.y0 < inner.y0 < inner.y1 < extent.y1
    assert problems(fig) == []
    small.set_position((0.5 * (extent.x0 + extent.x1), 0.5 * (extent.y0 + extent.y1)))
    assert any("annotation 'x'" in p for p in problems(fig))
