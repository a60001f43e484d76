"""The paper figures are fit for a paper: at least 1,000 px wide at 150 dpi or more, written in
the format ``lgraph reproduce --format`` names, legends that never cover data (Fig. 6a's
twelve entries included), and a colour of its own for every case."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from figure_checks import legend_overlaps, png_size_and_dpi, repeated_styles

from lgraph.cli.main import main

pytestmark = pytest.mark.needs_extra("matplotlib")


@pytest.fixture(scope="module")
def fig5b_files(tmp_path_factory):
    """``lgraph reproduce fig5b`` in each format (the quickest figure: one 0.4 s run)."""
    out = tmp_path_factory.mktemp("figures")
    for fmt in ("png", "svg", "pdf"):
        assert main(["reproduce", "fig5b", "--out", str(out), "--format", fmt]) == 0
    return out


def test_png_is_wide_enough_at_150_dpi(fig5b_files):
    import matplotlib.image

    width, height, dpi = png_size_and_dpi(fig5b_files / "fig5b.png")
    assert width >= 1000 and dpi is not None and dpi >= 150 - 0.5
    pixels = matplotlib.image.imread(fig5b_files / "fig5b.png")  # the decoder agrees
    assert pixels.shape[1] == width and pixels.shape[0] == height


def test_each_format_writes_a_valid_file_of_that_format(fig5b_files):
    pdf = (fig5b_files / "fig5b.pdf").read_bytes()
    assert pdf.startswith(b"%PDF-") and pdf.rstrip().endswith(b"%%EOF")
    root = ET.parse(fig5b_files / "fig5b.svg").getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert len(root.findall(".//{http://www.w3.org/2000/svg}path")) > 10  # drawn, not empty
    assert (fig5b_files / "fig5b.json").exists()


def test_reproduce_refuses_an_unknown_format(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["reproduce", "fig5b", "--out", str(tmp_path), "--format", "jpeg"])
    assert "invalid choice: 'jpeg'" in capsys.readouterr().err


def test_fig5b_legends_beside_the_data_and_styles_distinct():
    from lgraph.systems.servo.figures import fig5b

    fig = fig5b()["figure"]
    assert legend_overlaps(fig) == []
    assert repeated_styles(fig) == []


def _fig6a_like_runs(cases):
    """Runs shaped as Fig. 6a's: a 1 Hz, 20 mm reference about mid-stroke and errors that fill
    the error axis (+-60 mm) over the whole time span, where an inside legend must cover them."""
    t = np.linspace(0.0, 2.0, 4001)
    xd = 0.1 + 0.02 * np.sin(2 * math.pi * t)
    data = []
    for k, _ in enumerate(cases):
        runs = {}
        for kind, scale in (("model_based", 0.002), ("pd", 0.055), ("model_based_full", 0.0004)):
            e = scale * np.sin(2 * math.pi * (t + k / 7)) * (1 + 0.05 * k)
            runs[kind] = (t, xd, xd + e, e)
        data.append(runs)
    return data


def test_fig6a_legend_of_every_run_covers_no_data_and_cases_have_their_own_colour():
    """Six cases, three controllers each (the paper's two and model_based_full): 18 entries."""
    from matplotlib.colors import to_rgba

    from lgraph.systems.servo.figures import FIG6A_CASES, MOTION_KINDS, draw_fig6a

    fig = draw_fig6a(FIG6A_CASES, _fig6a_like_runs(FIG6A_CASES))
    errors = fig.axes[1]
    labels = [t.get_text() for t in errors.get_legend().get_texts()]
    assert len(labels) == len(MOTION_KINDS) * len(FIG6A_CASES) == 18
    assert legend_overlaps(fig) == []
    assert repeated_styles(fig) == []
    colour = {}
    for line in errors.get_lines():
        case = line.get_label().split(" ", 1)[1]  # "MB 100 kg 30 deg" -> the case
        colour.setdefault(case, set()).add(to_rgba(line.get_color()))
    assert len(colour) == 6 and all(len(c) == 1 for c in colour.values())
    assert len({next(iter(c)) for c in colour.values()}) == 6  # six distinct colours


def test_the_check_finds_a_legend_over_data():
    """The overlap check is not vacuous: a legend placed over the lines is found."""
    from lgraph.systems.servo.figure_style import figure

    fig, (ax,) = figure(1)
    t = np.linspace(0, 1, 200)
    for k in range(12):
        ax.plot(t, np.sin(2 * math.pi * t + k), label=f"case {k}")
    ax.legend(loc="center", ncol=2)
    assert legend_overlaps(fig)
    ax.plot(t, np.sin(2 * math.pi * t), color="C0", label="again")
    assert any("'again'" in m for m in repeated_styles(fig))


def _effects_like_metrics():
    """Metrics shaped as ``effects()`` writes them (every case name it has), with ratios that
    fill the axes over the whole frequency span, where an inside legend must cover them."""
    from lgraph.systems.servo.effects import PLANT_EFFECTS, SWITCH_CASES

    fs = [float(f) for f in range(1, 11)]
    top = [*PLANT_EFFECTS, "amplitude_1mm", "amplitude_4mm"]
    rows = {k: {"controller": "model_based",
                "amplitude_ratio": [0.9 + 0.02 * j + 0.01 * (f % 3) for f in fs]}
            for j, k in enumerate(top)}
    rows["ports_measured"] = {"controller": "model_based_full",
                              "amplitude_ratio": [1.0 - 0.005 * f for f in fs]}
    for j, k in enumerate(SWITCH_CASES):
        rows[k] = {"controller": "model_based_full",
                   "amplitude_ratio": [0.82 + 0.022 * j + 0.003 * (f % 4) for f in fs]}
    return {"frequencies_hz": fs, "fig6b": rows}


def test_effects_figure_follows_the_paper_figure_style(tmp_path):
    """The effects figure (``lgraph reproduce effects``): 1,200 px at 150 dpi, legends beside
    the data, a colour per case, written by figure_style.save, the pyplot backend untouched."""
    import matplotlib

    from lgraph.systems.servo.effects import _plot
    from lgraph.systems.servo.figure_style import save

    backend = matplotlib.get_backend()
    fig = _plot(_effects_like_metrics())
    assert matplotlib.get_backend() == backend
    assert legend_overlaps(fig) == []
    assert repeated_styles(fig) == []
    assert all(len(ax.get_legend().get_texts()) >= 8 for ax in fig.axes)
    save(tmp_path, "effects", {"figure": "effects"}, fig, fmt="png")
    width, _height, dpi = png_size_and_dpi(tmp_path / "effects.png")
    assert width >= 1000 and dpi is not None and dpi >= 150 - 0.5


def test_effects_refuses_an_unknown_format_before_running():
    from lgraph.systems.servo.effects import effects

    with pytest.raises(ValueError, match="'jpeg'"):
        effects(fmt="jpeg")
