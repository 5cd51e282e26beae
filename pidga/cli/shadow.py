"""A folder named ``pidga`` in the working directory, said before it misleads.

Python started in a folder (``python -c``, ``python -m``, a script kept there) searches that
folder first; a sub-folder ``pidga`` without ``__init__.py`` there (a clone of pidga, seen from
its parent) is an empty namespace package. An install whose import hook is asked only after
every ``sys.path`` folder (setuptools' default editable mode, which pidga's own
``pyproject.toml`` no longer gets: it installs the project folder as a plain path) then loses to
it, and ``pidga.tune`` is "not an attribute". The ``pidga`` command itself is not affected (its
first path is its script's folder), so it says so for the Python the user runs next.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from importlib.machinery import PathFinder
from pathlib import Path


def shadowing_folder(cwd: str | os.PathLike[str] | None = None, path: Sequence[str] | None = None) -> Path | None:
    """``cwd/pidga`` if Python started in ``cwd`` would import it instead of the installed
    pidga; ``path`` is the rest of that Python's search path (default this one's, after its
    first entry)."""
    where = Path(os.getcwd() if cwd is None else cwd)
    folder = where / "pidga"
    if not folder.is_dir() or (folder / "__init__.py").is_file():
        return None  # nothing there, or the source package itself (working in a clone)
    search = [str(where), *(sys.path[1:] if path is None else path)]
    spec = PathFinder.find_spec("pidga", search)
    if spec is None or spec.origin is not None:
        return None  # a regular package is found first: the folder loses to it
    return folder


def warning(cwd: str | os.PathLike[str] | None = None, path: Sequence[str] | None = None) -> str | None:
    """The one-line warning for :func:`shadowing_folder`, or None."""
    folder = shadowing_folder(cwd, path)
    if folder is None:
        return None
    return (
        f"Python started in {folder.parent} (python -c, scripts there) imports the folder {folder} "
        "as an empty 'pidga' package instead of the installed pidga; reinstall from the clone "
        "(pip install -e .: a plain path that the folder cannot shadow) or work in another folder"
    )
