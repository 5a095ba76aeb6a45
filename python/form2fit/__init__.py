"""form2fit: kit assembly learned from disassembly (Form2Fit, ICRA 2020), a C++ core for Python.

The calls are thin wrappers over the C++ library that the `form2fit` command runs:

- kits: ``list_kits()``, ``load_kit(name_or_path)``, ``make_kit(meshes, out, ...)``, :class:`Kit`
- the simulated cell: :class:`Cell` (``reset``, ``observe``, ``step``, ``judge``,
  ``oracle_action``, ``random_action``)
- perception for real sensors: ``compute_heightmap(depth, intensity, intrinsics, camera_pose)``,
  ``read_frame``, ``write_frame``, :class:`Heightmap`, :class:`Workspace`, ``sensor_profile``
- models: :class:`Model` (``load``, maps, descriptors, ``plan``), :class:`Agent`, ``set_threads``
- data and training: :class:`Dataset` (steps and their labels as arrays), ``collect(...)``,
  ``train(...)`` with progress callbacks; Ctrl-C stops either, resumable

Units are SI (metres, radians) in the world frame W unless a name says otherwise (``_mm``).
Errors of the C++ core arrive as ValueError (bad input), FileNotFoundError (a missing file) or
OSError (a file that could not be written: a full disk), with the core's message. docs/PYTHON.md has the whole API.
"""

import os as _os


def _find_data_dir():
    """share/form2fit of the build tree or the install prefix, if FORM2FIT_DATA is not set."""
    here = _os.path.dirname(_os.path.abspath(__file__))
    for rel in ("../../share/form2fit",          # BUILD/python/form2fit -> BUILD/share/form2fit
                "../../../../share/form2fit"):   # PREFIX/lib/python3/dist-packages/form2fit
        candidate = _os.path.normpath(_os.path.join(here, rel))
        if _os.path.isdir(_os.path.join(candidate, "kits")):
            return candidate
    return None


if "FORM2FIT_DATA" not in _os.environ:
    _data = _find_data_dir()
    if _data:
        _os.environ["FORM2FIT_DATA"] = _data

from ._core import (  # noqa: E402  (the data folder must be known first)
    Agent,
    Cell,
    Dataset,
    Heightmap,
    Kit,
    Model,
    Workspace,
    __version__,
    collect,
    commit,
    compute_heightmap,
    list_kits,
    load_kit,
    make_kit,
    merge_shards,
    read_frame,
    sensor_profile,
    set_threads,
    train,
    write_frame,
)

__all__ = [
    "Agent", "Cell", "Dataset", "Heightmap", "Kit", "Model", "Workspace", "__version__", "collect",
    "commit", "compute_heightmap", "list_kits", "load_kit", "make_kit", "merge_shards", "read_frame",
    "sensor_profile", "set_threads", "train", "write_frame",
]
