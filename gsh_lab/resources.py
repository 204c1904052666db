"""Where the shipped protocols and parameter sets are.

They live at the top level of the source tree (``protocols/``,
``parameter_sets/``) and are installed as the data packages
``gsh_lab.protocols`` and ``gsh_lab.parameter_sets`` (see ``pyproject.toml``),
so a non-editable ``pip install .`` carries them. Running from a source tree
that is not installed falls back to the top-level folders.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_KINDS = {"protocols": "gsh_lab.protocols", "parameter_sets": "gsh_lab.parameter_sets"}


def shipped_dir(kind: str) -> Path:
    """Folder holding the shipped files of ``kind`` (``protocols`` or ``parameter_sets``)."""
    package = _KINDS[kind]
    try:
        root = resources.files(package)
        path = Path(str(root))
        if path.is_dir():
            return path
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parent.parent / kind


def shipped_files(kind: str) -> dict[str, Path]:
    """``{name: path}`` of the shipped YAML files of ``kind``, sorted by name."""
    folder = shipped_dir(kind)
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}
