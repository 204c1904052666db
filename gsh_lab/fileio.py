"""Atomic file writes: a file is either complete or absent, never half-written.

Every writer of the package goes through these: the data lands under a temporary
name in the target's folder and is renamed into place only when complete (an
interruption removes the temporary file).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path


def atomic_write(path: str | Path, data: str | bytes | Iterable[bytes],
                 newline: str | None = None) -> Path:
    """Write ``data`` (text as UTF-8, bytes, or several byte buffers) to ``path`` atomically.

    ``newline`` is passed to :func:`open` for text (``""``: no translation, e.g. CSV).
    """
    path = Path(path)
    text = isinstance(data, str)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        if text:
            with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as fh:
                fh.write(data)
        else:
            with os.fdopen(fd, "wb") as fh:
                for part in [data] if isinstance(data, (bytes, bytearray, memoryview)) else data:
                    fh.write(part)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_output(path: str | Path, write: Callable[[str], object]) -> Path:
    """``write(tmp_name)`` writes the file (a figure, an HDF5 file, ...) under a temporary
    name with the target's suffix; it lands at ``path`` only when ``write`` returns."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def save_figure(fig, path: str | Path, **savefig_kwargs) -> Path:
    """``fig.savefig`` to ``path`` atomically (the format follows the suffix)."""
    suffix = Path(path).suffix.lstrip(".") or None
    return atomic_output(path, lambda tmp: fig.savefig(tmp, format=suffix, **savefig_kwargs))
