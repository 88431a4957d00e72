"""gearml.plots.ml: the evaluation figures (Agg canvases for MLflow), their axes and units."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from gearml.plots import ml


def _labels(fig):
    return [(a.get_xlabel(), a.get_ylabel()) for a in fig.axes]


def _written(fig, tmp_path, name):
    p = tmp_path / f"{name}.png"
    fig.savefig(p)
    assert p.stat().st_size > 1000
    return p


def _conditions():
    return pd.DataFrame({"speed_rpm": [300.0, 500.0, 300.0, 500.0], "torque_nm": [5.0, 5.0, 10.0, 10.0],
                         "accuracy": [1.0, 0.5, 0.25, np.nan], "n": [4, 2, 4, 0]})


def test_confusion_figure(tmp_path):
    fig = ml.confusion_figure(np.array([[3, 1], [0, 4]]), ["healthy", "faulty"], "detection")
    assert isinstance(fig, Figure) and _labels(fig) == [("predicted", "true"), ("", "count")]
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["healthy", "faulty"]
    assert sorted(t.get_text() for t in ax.texts) == ["0", "1", "3", "4"]     # every count shown
    _written(fig, tmp_path, "confusion")


def test_roc_figure(tmp_path):
    fig = ml.roc_figure({"model": (np.array([0, 0, 1.0]), np.array([0, 1.0, 1.0]), 1.0)})
    assert _labels(fig) == [("false positive rate", "true positive rate")]
    assert "model (AUROC 1.000)" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    _written(fig, tmp_path, "roc")


def test_condition_heatmap_figure(tmp_path):
    fig = ml.condition_heatmap_figure(_conditions(), "accuracy")
    assert _labels(fig)[0] == ("speed (rpm)", "torque (N m)")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["300", "500"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["5", "10"]
    assert sorted(t.get_text() for t in ax.texts) == ["0.25\n(n=4)", "0.50\n(n=2)", "1.00\n(n=4)"]
    _written(fig, tmp_path, "conditions")


def test_condition_heatmap_bins_drawn_operating_points(tmp_path):
    """2,000 gearboxes each at its own duty point (the full-size design): 8 x 8 binned cells,
    not 2,000 x 2,000, with the recording-weighted accuracy of each bin."""
    rng = np.random.default_rng(0)
    t = pd.DataFrame({"speed_rpm": rng.uniform(200, 600, 2000), "torque_nm": rng.uniform(5, 15, 2000),
                      "accuracy": rng.choice([0.0, 1.0], 2000), "n": 1})
    fig = ml.condition_heatmap_figure(t, "accuracy")
    ax = fig.axes[0]
    assert ax.images[0].get_array().shape == (ml.CONDITION_BINS, ml.CONDITION_BINS)
    assert _labels(fig)[0] == ("speed (rpm), binned", "torque (N m), binned")
    assert ax.get_xticklabels()[0].get_text().startswith("2") and "-" in ax.get_xticklabels()[0].get_text()
    shown = sum(int(x.get_text().split("n=")[1].rstrip(")")) for x in ax.texts)
    assert shown == 2000                                        # every recording in one cell
    assert fig.get_size_inches()[0] < 15
    _written(fig, tmp_path, "binned")


def _colour_bar_label(fig, ax):
    """The label of the colour bar of the image on ``ax`` (None without one)."""
    cb = ax.images[0].colorbar
    return None if cb is None else cb.ax.get_ylabel()


def test_heat_maps_where_colour_carries_a_value_have_a_colour_bar():
    fig = ml.condition_heatmap_figure(_conditions(), "accuracy")
    assert len(fig.axes) == 2 and _colour_bar_label(fig, fig.axes[0]) == "accuracy (fraction correct)"
    assert fig.axes[0].images[0].get_clim() == (0, 1)          # the whole range: compares between runs
    fig = ml.confusion_figure(np.array([[3, 1], [0, 4]]), ["healthy", "faulty"], "x", value_label="windows")
    assert _colour_bar_label(fig, fig.axes[0]) == "windows" and fig.axes[0].images[0].get_clim() == (0, 4)
    t = pd.DataFrame({"indicator": ["a"], "sim_auroc": [0.7]})
    fig = ml.indicator_auroc_figure(t)
    assert _colour_bar_label(fig, fig.axes[0]).startswith("AUROC")


def test_learning_curve_figure(tmp_path):
    epochs = [{"train_loss": 1.0, "val_loss": 1.2}, {"train_loss": 0.5, "val_loss": 0.8},
              {"train_loss": 0.3, "val_loss": 0.9}]
    fig = ml.learning_curve_figure(epochs, best_epoch=1)
    assert _labels(fig) == [("epoch", "loss")]
    ax = fig.axes[0]
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), [1.2, 0.8, 0.9])
    assert "kept epoch 1" in [t.get_text() for t in ax.get_legend().get_texts()]
    _written(fig, tmp_path, "learning")


def test_importance_figure_shows_the_top_features_largest_first(tmp_path):
    fig = ml.importance_figure(["a", "b", "c", "d"], [0.1, 0.4, 0.3, 0.2], "importance", top=3,
                               xlabel="decrease in balanced accuracy")
    ax = fig.axes[0]
    # barh draws bottom-up: the largest is the top row
    assert [t.get_text() for t in ax.get_yticklabels()] == ["d", "c", "b"]
    np.testing.assert_allclose([p.get_width() for p in ax.patches], [0.2, 0.3, 0.4])
    assert ax.get_xlabel() == "decrease in balanced accuracy" and not ax.texts and ax.get_title() == "importance"
    _written(fig, tmp_path, "importance")


def test_importance_figure_leaves_out_zero_features_and_says_so(tmp_path):
    fig = ml.importance_figure(["a", "b", "c", "d", "e"], [0.0, 0.2, 0.0, -0.05, 0.0], "imp")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["d", "b"]   # a negative one is kept
    assert ax.get_title() == "imp\nall 2 non-zero; 3 of 5 at zero, not drawn"
    fig = ml.importance_figure(list("abcde"), [0.0, 0.2, 0.1, -0.05, 0.0], "imp", top=2)
    assert fig.axes[0].get_title() == "imp\ntop 2 of 3 non-zero; 2 of 5 at zero, not drawn"
    fig = ml.importance_figure(["a", "b"], [0.0, 0.0], "imp")
    assert not fig.axes[0].patches and fig.axes[0].get_title() == "imp\nall 2 features at zero"
    assert [t.get_text() for t in fig.axes[0].texts] == ["no feature changes the score when permuted"]
    _written(fig, tmp_path, "all_zero")


def test_examples_figure_titles_true_and_predicted_with_axes_and_one_colour_bar(tmp_path):
    rows = pd.DataFrame({"grade_name": ["healthy", "severe"]})
    images = np.stack([np.full((1, 8, 8), -20.0), np.linspace(-80, 0, 64).reshape(1, 8, 8)])
    fig = ml.examples_figure(images, rows, ["healthy", "healthy"], "examples",
                             extent=(0.0, 0.5, 0.0, 5000.0), xlabel="time in the window (s)",
                             ylabel="frequency (Hz)", value_label="STFT level (dB re 1 m/s²)")
    panels, bar = fig.axes[:2], fig.axes[2:]
    assert [a.get_title() for a in panels] == ["true healthy\npredicted healthy", "true severe\npredicted healthy"]
    assert [a.title.get_color() for a in panels] == ["tab:green", "tab:red"]     # wrong in red
    assert [a.get_xlabel() for a in panels] == ["time in the window (s)"] * 2
    assert panels[0].get_ylabel() == "frequency (Hz)"
    assert panels[0].images[0].get_extent() == [0.0, 0.5, 0.0, 5000.0]
    # one scale for all panels, fitted to them, and one colour bar naming it
    assert {a.images[0].get_clim() for a in panels} == {(-80.0, 0.0)}
    assert len(bar) == 1 and bar[0].get_ylabel() == "STFT level (dB re 1 m/s²)"
    _written(fig, tmp_path, "examples")


def test_indicator_auroc_figure(tmp_path):
    t = pd.DataFrame({"indicator": ["x_fm4", "y_fm4"], "sim_pinion_auroc": [1.0, 0.5],
                      "real_a1_auroc": [0.75, 0.25], "note": ["a", "b"]})
    fig = ml.indicator_auroc_figure(t)
    ax = fig.axes[0]
    assert [x.get_text() for x in ax.get_xticklabels()] == ["sim_pinion", "real_a1"]
    assert [x.get_text() for x in ax.get_yticklabels()] == ["x_fm4", "y_fm4"]
    assert sorted(x.get_text() for x in ax.texts) == ["0.25", "0.50", "0.75", "1.00"]
    _written(fig, tmp_path, "indicators")


def test_bad_inputs_raise():
    with pytest.raises(KeyError):
        ml.condition_heatmap_figure(_conditions().drop(columns="accuracy"), "x")
    with pytest.raises(KeyError):
        ml.learning_curve_figure([{"train_loss": 1.0}], 0)
    with pytest.raises(ValueError, match="one value per name"):
        ml.importance_figure(["a"], [0.1, 0.2], "x")


def test_reliability_figure(tmp_path):
    from gearml.models.metrics import expected_calibration_error, reliability_table
    y, p = [0, 0, 1, 1, 1, 0], [0.1, 0.3, 0.8, 0.9, 0.6, 0.55]
    fig = ml.reliability_figure(reliability_table(y, p), expected_calibration_error(y, p))
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("mean predicted") and ax.get_ylabel() == "observed fraction faulty"
    assert "ECE" in ax.get_legend().get_texts()[1].get_text()
    fig.savefig(tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 0
