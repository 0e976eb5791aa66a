"""Files and the terminal: scene files, run folders, loading, tables, figures, commands.

Layer 4 of the pipeline (model -> numerics -> run -> **io** -> analysis -> batch -> inverse
-> verification): it may import ``model``, ``numerics``, ``run`` and ``_checks``, never the
layers that analyse or batch runs (their commands register themselves in
``mol_drum.__main__``).

Main names:

.. autosummary::
   :nosignatures:

   ~mol_drum.io.scenefile.read_scene
   ~mol_drum.io.scenefile.write_scene_file
   ~mol_drum.io.scenefile.SceneFile
   ~mol_drum.io.reading.load
   ~mol_drum.io.export.save
   ~mol_drum.io.export.write_run
   ~mol_drum.io.tables.write_rows
   ~mol_drum.io.tables.read_rows

Modules: :mod:`~mol_drum.io.scenefile` (TOML scene files: scene, ``[grid]``, ``[solver]``),
:mod:`~mol_drum.io.runfolder` (all-or-nothing output folders that keep a user's files),
:mod:`~mol_drum.io.export` (writing a run), :mod:`~mol_drum.io.reading` (``load``, which
trusts nothing), :mod:`~mol_drum.io.tables` (the one CSV writer and reader),
:mod:`~mol_drum.io.plot` (the paper's figures, also ``mol_drum.plot``),
:mod:`~mol_drum.io.figures` (the house style every layer's figures share),
:mod:`~mol_drum.io.data_model` (a record in phi against its model, on one scale),
:mod:`~mol_drum.io.movie` (the animation), :mod:`~mol_drum.io.cli` (``python -m mol_drum``).

How to extend:

- A file a run writes: ``export.write_run`` writes it and ``runfolder.RUN_FILES`` lists it
  (or ``--force`` refuses to replace it); ``reading.load`` reads and checks it.
- A figure of a run: a function of a Result in ``plot.py`` built on ``figures.py``, listed
  in ``plot.run_figures`` if every run folder should have it.
- A command: a ``register(subparsers)`` in the module of its layer (docs/architecture.md).
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "read_scene": ".scenefile", "read_scene_file": ".scenefile",
    "write_scene_file": ".scenefile", "SceneFile": ".scenefile", "KEYS": ".scenefile",
    "load": ".reading", "save": ".export", "write_run": ".export",
    "write_rows": ".tables", "read_rows": ".tables",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
