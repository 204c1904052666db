"""Where the shipped protocols and parameter sets are.

They live at the top level of the source tree (``protocols/``,
``parameter_sets/``) and are installed as the data packages
``gsh_lab.protocols`` and ``gsh_lab.parameter_sets`` (see ``pyproject.toml``),
so a non-editable ``pip install .`` carries them. Running from a source tree
that is not installed falls back to the top-level folders.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def shipped_dir(kind: str) -> Path:
    """Folder holding the shipped files of ``kind`` (``protocols``, ``parameter_sets`` or
    ``data``: the measured curves, installed as ``gsh_lab.data``)."""
    if kind not in ("protocols", "parameter_sets", "data"):
        raise ValueError(f"unknown kind of shipped file: {kind!r}")
    inside = _PACKAGE / kind  # installed: gsh_lab/protocols, gsh_lab/parameter_sets
    if inside.is_dir():
        return inside
    return _PACKAGE.parent / kind  # source tree or editable install: the top-level folders


def shipped_files(kind: str) -> dict[str, Path]:
    """``{name: path}`` of the shipped YAML files of ``kind``, sorted by name."""
    folder = shipped_dir(kind)
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}
