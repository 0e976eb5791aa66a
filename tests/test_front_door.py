"""The front door and the layers' front pages: one import for a user's names, every layer
introduces itself, every listed name resolves, and each name has one home."""

import importlib
import inspect

import pytest

import mol_drum

LAYERS = ["model", "numerics", "run", "io", "analysis", "batch", "inverse", "verification"]
@pytest.mark.parametrize("name", ["Solver", "Diagram", "CrossSection", "fit", "compare",
                                  "Progress", "read_scene", "DEFAULT_GRID", "solve", "sweep",
                                  "load"])
def test_front_door_names(name):
    assert name in mol_drum.__all__
    value = getattr(mol_drum, name)
    assert inspect.getdoc(value) or name == "DEFAULT_GRID"


def test_front_door_names_are_their_homes():
    from mol_drum.analysis.compare import compare
    from mol_drum.analysis.diagram import Diagram
    from mol_drum.inverse.fitting import fit
    from mol_drum.io.reading import load
    from mol_drum.io.scenefile import read_scene_file
    from mol_drum.numerics.grid import DEFAULT_GRID, Grid
    from mol_drum.numerics.method import Solver
    from mol_drum.run.progress import Progress

    assert (mol_drum.Solver, mol_drum.Diagram, mol_drum.fit, mol_drum.compare,
            mol_drum.Progress, mol_drum.load) == (Solver, Diagram, fit, compare, Progress, load)
    assert mol_drum.read_scene is read_scene_file
    assert isinstance(mol_drum.DEFAULT_GRID, Grid) and mol_drum.DEFAULT_GRID is DEFAULT_GRID
    assert "CrossSection" in mol_drum.__all__


def test_plot_is_an_importable_module():
    from mol_drum.io import plot as io_plot
    from mol_drum.plot import diagram

    assert diagram is io_plot.diagram
    assert importlib.import_module("mol_drum.plot") is mol_drum.plot


@pytest.mark.parametrize("layer", LAYERS)
def test_every_layer_introduces_itself(layer):
    package = importlib.import_module(f"mol_drum.{layer}")
    doc = inspect.getdoc(package) or ""
    assert len(doc.splitlines()) >= 10, f"mol_drum.{layer} has no front page"
    assert "may import" in doc and "Main names" in doc and "How to extend" in doc
    assert package.__all__
    for name in package.__all__:
        assert getattr(package, name) is not None, f"mol_drum.{layer}.{name}"
    assert set(package.__all__) <= set(dir(package))


@pytest.mark.parametrize("layer", LAYERS)
def test_lazy_names_stay_in_their_layer(layer):
    """The lazy tables are strings the import guard (test_layers) cannot see: each name of a
    layer's front page must come from that layer."""
    package = importlib.import_module(f"mol_drum.{layer}")
    for name in package.__all__:
        value = getattr(package, name)
        home = getattr(value, "__module__", None) or type(value).__module__
        if home.startswith("mol_drum.") and not isinstance(value, (dict, tuple, str)):
            assert home.startswith(f"mol_drum.{layer}."), f"{layer}.{name} from {home}"


def test_one_home_per_name():
    import mol_drum.inverse
    from mol_drum.io import export, scenefile
    from mol_drum.numerics import operator

    analysis_names = {"Diagram", "track_pulses", "PulseTracks", "fit_velocity",
                      "VelocityFit", "estimate_diffusivity", "DiffusivityEstimate",
                      "paper_estimates", "PaperEstimates"}
    assert not analysis_names & set(mol_drum.inverse.__all__)
    assert not any(hasattr(mol_drum.inverse, n) for n in analysis_names)
    assert "Solver" not in scenefile.__all__
    assert "DEFAULT_SCHEME" not in operator.__all__ and "SCHEMES" not in operator.__all__
    assert "load" not in export.__all__ and not hasattr(export, "FIGURES")


def test_import_mol_drum_stays_light():
    import subprocess
    import sys

    code = ("import sys, mol_drum; print(sorted(m for m in sys.modules "
            "if m.startswith(('scipy', 'sksundae', 'matplotlib', 'mol_drum.'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "['mol_drum._lazy']"
