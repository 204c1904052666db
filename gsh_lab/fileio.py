"""File writes that fail cleanly: complete or absent, never half-written, never a crash.

Every writer of the package goes through these:

* :func:`check_writable` -- before any computation, every output path: its folder
  exists and takes a file (exit 2 if not), and the disk has room for a first block
  (exit 1 if not);
* :func:`atomic_write`, :func:`atomic_output` -- the data lands under a temporary name
  in the target's folder (:func:`temporary_file`: with the mode a plain ``open`` gives,
  ``0666 & ~umask``) and is renamed into place only when complete;
* :func:`write_hdf5` -- an HDF5 file is built in memory (the core driver) and its bytes
  written by :func:`atomic_write`: HDF5 crashes the process (a segmentation fault) when
  a write to a real file fails, e.g. on a full disk.

A failed write (no space, a quota, a file-size limit, ...) raises
:class:`~gsh_lab.errors.WriteError` (one line, exit code 1) after removing the
temporary file; an interruption removes it too.
"""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from gsh_lab.errors import InputError, WriteError
from gsh_lab.interrupt import check as check_interrupt

#: errors of a write that found no room: the computation is fine, the disk is not (exit 1)
NO_ROOM = {errno.ENOSPC, errno.EFBIG, getattr(errno, "EDQUOT", errno.ENOSPC)}
_WHY = {errno.ENOSPC: "no space left on the device", errno.EFBIG: "file too large (a file-size "
        "limit)", getattr(errno, "EDQUOT", -1): "disk quota exceeded",
        errno.EROFS: "read-only file system", errno.EACCES: "permission denied",
        errno.EPERM: "operation not permitted"}


def reason(exc: OSError) -> str:
    """An OS error's reason in a few words (no traceback text)."""
    return _WHY.get(exc.errno) or (os.strerror(exc.errno) if exc.errno else str(exc)).lower()


def write_error(path, exc: OSError) -> WriteError:
    return WriteError(f"{path}: cannot write: {reason(exc)}; nothing was written")


def check_writable(path: str | Path, what: str = "output") -> None:
    """Check, before any computation, that a file can be written at ``path``: raises
    InputError (exit 2) for a missing folder, a folder or a path that is not writable,
    WriteError (exit 1) for a disk or quota without room for a first block."""
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        raise InputError(f"{what} is a folder; name a file", str(path))
    if not folder.is_dir():
        raise InputError(f"folder {folder} does not exist", str(path))
    fd = -1
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=folder)
        os.write(fd, b"\0" * 4096)
    except OSError as exc:
        if exc.errno in NO_ROOM:
            raise write_error(path, exc) from None
        raise InputError(f"cannot write in folder {folder}: {reason(exc)}", str(path)) from None
    finally:
        if fd >= 0:
            os.close(fd)
            Path(probe).unlink(missing_ok=True)


def current_umask() -> int:
    """The process's umask (read from ``/proc/self/status`` where there is one; else by
    setting and restoring it, which is not thread-safe for an instant)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def temporary_file(path: str | Path, suffix: str = ".tmp") -> tuple[int, str]:
    """``(fd, name)`` of a new temporary file next to ``path`` (``.<name>.XXXX<suffix>``),
    with the mode ``open`` would give it (``0666 & ~umask``; ``mkstemp``'s is 0600, which
    the rename would carry over: results land readable in a shared lab folder)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent or ".")
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, 0o666 & ~current_umask())
    except BaseException:
        os.close(fd)
        Path(tmp).unlink(missing_ok=True)
        raise
    return fd, tmp


def _temporary(path: Path, suffix: str) -> tuple[int, str]:
    try:
        return temporary_file(path, suffix)
    except OSError as exc:
        raise write_error(path, exc) from None


def atomic_write(path: str | Path, data: str | bytes | Iterable[bytes],
                 newline: str | None = None) -> Path:
    """Write ``data`` (text as UTF-8, bytes, or several byte buffers) to ``path`` atomically.

    ``newline`` is passed to :func:`open` for text (``""``: no translation, e.g. CSV).
    """
    path = Path(path)
    fd, tmp = _temporary(path, ".tmp")
    try:
        try:
            if isinstance(data, str):
                with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as fh:
                    fd = -1
                    fh.write(data)
            else:
                buffers = [data] if isinstance(data, (bytes, bytearray, memoryview)) else data
                _write_buffers(fd, list(buffers))
            if fd >= 0:
                os.close(fd)
                fd = -1
            check_interrupt()
            os.replace(tmp, path)
        except OSError as exc:
            raise write_error(path, exc) from None
    except BaseException:
        if fd >= 0:
            os.close(fd)
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


#: the most buffers one ``os.writev`` call takes (POSIX IOV_MAX; 1024 on Linux)
_IOV_MAX = 1024
if hasattr(os, "sysconf"):
    try:
        _IOV_MAX = max(16, min(os.sysconf("SC_IOV_MAX"), 1024))
    except (OSError, ValueError):
        pass


def _write_buffers(fd: int, parts: list) -> None:
    """Write the buffers ``parts`` to ``fd`` one after the other: ``os.writev``, many
    buffers per system call and no copy (a sweep's journal entry is a header and its
    arrays), else (not POSIX) one joined write; a short write goes on where it ended."""
    views = [v for v in (memoryview(p).cast("B") for p in parts) if len(v)]
    if not hasattr(os, "writev"):  # pragma: no cover - not POSIX
        views = [memoryview(b"".join(views))]
    i = 0
    while i < len(views):
        batch = views[i:i + _IOV_MAX]
        written = os.writev(fd, batch) if hasattr(os, "writev") else os.write(fd, batch[0])
        for v in batch:
            if written >= len(v):
                written -= len(v)
                i += 1
            else:
                views[i] = v[written:]
                break


def atomic_output(path: str | Path, write: Callable[[str], object]) -> Path:
    """``write(tmp_name)`` writes the file (a figure, ...) under a temporary name with the
    target's suffix; it lands at ``path`` only when ``write`` returns."""
    path = Path(path)
    fd, tmp = _temporary(path, path.suffix)
    os.close(fd)
    try:
        try:
            write(tmp)
            check_interrupt()
            os.replace(tmp, path)
        except OSError as exc:
            raise write_error(path, exc) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


_IMAGES = [0]


def hdf5_image(fill: Callable, block_size: int = 1 << 20) -> bytes:
    """The bytes of an HDF5 file that ``fill(h5py_file)`` writes, built in memory."""
    import h5py

    _IMAGES[0] += 1
    with h5py.File(f"gsh-lab-{os.getpid()}-{_IMAGES[0]}.h5", "w", driver="core",
                   backing_store=False, block_size=block_size) as f:
        fill(f)
        f.flush()
        return f.id.get_file_image()


def write_hdf5(path: str | Path, fill: Callable) -> Path:
    """Write the HDF5 file that ``fill(h5py_file)`` fills to ``path`` atomically (built in
    memory: :func:`hdf5_image`)."""
    return atomic_write(path, hdf5_image(fill))


def save_figure(fig, path: str | Path, *, close: bool = False, **savefig_kwargs) -> Path:
    """``fig.savefig`` to ``path`` atomically (the format follows the suffix); ``close``:
    then close the (pyplot) figure, whether the write succeeded or not."""
    suffix = Path(path).suffix.lstrip(".") or None
    try:
        return atomic_output(path, lambda tmp: fig.savefig(tmp, format=suffix, **savefig_kwargs))
    finally:
        if close:
            import matplotlib.pyplot as plt

            plt.close(fig)


class Locked(Exception):
    """A folder is locked by another process (``pid``: its id, or ``'?'``)."""

    def __init__(self, pid):
        super().__init__(f"in use by process {pid}")
        self.pid = pid


def lock_folder(folder: str | Path) -> int:
    """Create ``folder`` if need be and lock it (``flock``, exclusive) for this process,
    whose pid goes into ``folder/owner``; returns the lock's file descriptor (close it to
    release; the lock also goes with the process). Raises :class:`Locked` if another
    process holds it. Without ``fcntl`` (not POSIX): no lock, -1."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return -1
    folder = Path(folder)
    for _ in range(5):
        folder.mkdir(exist_ok=True)
        fd = os.open(folder, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            try:
                pid = int((folder / "owner").read_text())
            except (OSError, ValueError):
                pid = "?"
            raise Locked(pid) from None
        try:
            if os.stat(folder).st_ino == os.fstat(fd).st_ino:  # not removed meanwhile
                (folder / "owner").write_text(str(os.getpid()))
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)
    raise Locked("?")
