"""A cross-section outside the drum or after the record is refused in fit, analyse and
inner_pulses, and one whose x range differs from the diagram's warns (issue 28 item 3,
reliability-3 R3-8)."""

import warnings

import numpy as np
import pytest

from mol_drum.analysis.consistency import check_section
from mol_drum.analysis.cross_section import CrossSection
from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.layers import inner_pulses
from mol_drum.model.params import Geometry


def _diagram(t_end=1.5, length=345.0):
    x = (np.arange(69) + 0.5) * length / 69
    t = np.linspace(0, t_end, 19)
    return Diagram(x, t, 0.5 + 0.1 * np.sin(x / 20)[None, :] * np.ones((t.size, 1)),
                   sigma=0.01)


def _section(x_mm=(0.0, 345.0), r_mm=(20.0, 40.0), t_h=1.5):
    nx, nr = 69, 20
    x = x_mm[0] + (np.arange(nx) + 0.5) * (x_mm[1] - x_mm[0]) / nx
    r = r_mm[0] + (np.arange(nr) + 0.5) * (r_mm[1] - r_mm[0]) / nr
    v = np.where(r[:, None] > 36.8, 0.5, 0.1 + 0.8 * (np.cos(x / 8.0)[None, :] > 0.9))
    return CrossSection(x, r, v, t_h=t_h, kind="photo", sigma=0.02)


BAD = [(dict(t_h=9.0), "t_h = 9 h is after the diagram"),
       (dict(x_mm=(400.0, 745.0)), "x = 400..745 mm, outside the drum"),
       (dict(r_mm=(50.0, 60.0)), "r = 50..60 mm, outside the drum")]


@pytest.mark.parametrize("kw, words", BAD)
def test_fit_refuses_a_section_outside_the_drum_or_after_the_record(kw, words):
    from mol_drum.inverse.fitting import fit

    with pytest.raises(ValueError, match=words):
        fit(_diagram(), cross_section=_section(**kw), free=("diffusion.surface_axial",),
            polish=None)


@pytest.mark.parametrize("kw, words", BAD)
def test_inner_pulses_refuses_them_given_the_drum_and_the_record(kw, words):
    with pytest.raises(ValueError, match=words):
        inner_pulses(_section(**kw), r_b=36.8, geometry=Geometry(), diagram=_diagram())


def test_a_section_over_part_of_the_diagram_warns_and_a_good_one_does_not():
    with pytest.warns(UserWarning, match="x = 0..100 mm, the diagram 0..345 mm"):
        check_section(_section(x_mm=(0.0, 100.0)), diagram=_diagram(), geometry=Geometry())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_section(_section(), diagram=_diagram(), geometry=Geometry(), duration_h=1.5)
        check_section(_section(t_h=1.54), diagram=_diagram())          # within half a row
    with pytest.raises(ValueError, match="after the scene's duration"):
        check_section(_section(t_h=1.5), duration_h=1.0)


@pytest.mark.parametrize("option, value, words", [
    ("--section-t-h", "9", "--section-t-h = 9 h is after the diagram"),
    ("--section-x-mm", "400,745", "--section-x-mm: the section spans x = 400..745")])
def test_analyse_refuses_them_before_the_analysis(tmp_path, capsys, option, value, words):
    from PIL import Image

    from mol_drum.__main__ import main

    f = tmp_path / "f"
    f.mkdir()
    for i in range(3):
        Image.fromarray(np.full((12, 345), 200, np.uint8)).save(f / f"f{i}.png")
    Image.fromarray(np.full((20, 345), 100, np.uint8)).save(tmp_path / "cut.png")
    args = ["analyse", str(f), "--x-mm", "0,345", "--cols", "0,345", "--rows", "2,10",
            "--every-h", "0.5", "--quiet", "--out", str(tmp_path / "r"), "--section",
            str(tmp_path / "cut.png"), "--section-x-mm", "0,345", option, value]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert words in err and not (tmp_path / "r").exists()


def test_a_bare_inner_pulses_says_what_to_pass_and_refuses_what_it_can():
    """Without the drum or the record a section cannot be checked against them: a warning
    names geometry= and diagram=; x below 0 is outside every drum and is refused."""
    with pytest.warns(UserWarning, match="not checked against the drum; pass geometry="):
        inner_pulses(_section(x_mm=(400.0, 745.0)), r_b=36.8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inner_pulses(_section(), r_b=36.8, geometry=Geometry())
        inner_pulses(_section(), r_b=36.8, diagram=_diagram())
    with pytest.raises(ValueError, match="below 0: the drum's axis starts at x = 0"):
        inner_pulses(_section(x_mm=(-100.0, 245.0)), r_b=36.8)


@pytest.mark.parametrize("kw, words", BAD[:2])
def test_paper_estimates_refuses_them_before_the_work(kw, words):
    from mol_drum.analysis.diffusivity import paper_estimates

    with pytest.raises(ValueError, match=words):
        paper_estimates(_diagram(), _section(**kw), geometry=Geometry())


def test_a_section_over_part_of_the_diagram_is_warned_once_in_analyse_and_estimates():
    d, cs = _diagram(), _section(x_mm=(0.0, 100.0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_section(cs, diagram=d, names={"x": "--section-x-mm"})
        check_section(cs, diagram=d)
        check_section(cs, diagram=_diagram())            # another record: warned again
    assert [str(w.message)[:16] for w in caught] == ["--section-x-mm: ",
                                                     "cross_section.x_"]
