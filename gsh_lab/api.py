"""The Python API: what the command line does, for notebooks and scripts.

Exported from the package (``import gsh_lab``)::

    gsh_lab.run(protocol, *, params=None, set=None, level=None, method=None, rtol=None,
                output=None, overwrite=False) -> Result
    gsh_lab.open_result(path, run=None) -> Result
    gsh_lab.sweep(sweep, output, *, jobs=None, seed=None, chunk=None, ...) -> Sweep
    gsh_lab.open_sweep(path) -> Sweep

:class:`~gsh_lab.result.reader.Result` (samples and stages by name, arrays with units,
attributes, status, ``to_dataframe()``, ``to_xarray()``, ``plot()``, ``save()``) and
:class:`~gsh_lab.result.summary.Sweep` (``summary``, ``run(id)``) are the reading side
(:mod:`gsh_lab.result.reader`, :mod:`gsh_lab.result.summary`).

``gsh_lab.run`` goes through the same functions as ``gsh-lab run`` (load the protocol,
build the scene, run it, write the file), so a file it writes equals the command's
(a test compares every dataset and attribute but the wall-clock times); its
``command`` attribute is the equivalent command line.

Bad input raises :class:`gsh_lab.errors.InputError`, whose message is the command's
one-line error (``protocol.yaml: stages[2].control.radial: unknown unit 'kpa'``).

The name ``gsh_lab.sweep`` is also the batch subpackage (:mod:`gsh_lab.sweep`, with
``run_sweep``, ``read_run``, ``read_summary``): that module is *callable*, and calling it
is :func:`sweep` here. So ``gsh_lab.sweep(...)`` runs a sweep and
``from gsh_lab.sweep import read_run`` keeps working, whichever was touched first.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from gsh_lab.errors import InputError
from gsh_lab.result.reader import Result, open_result
from gsh_lab.result.summary import Sweep, open_sweep

__all__ = ["Result", "Sweep", "load", "open_result", "open_sweep", "run", "sweep"]


def _overrides(values) -> dict[str, str]:
    """``set=`` as ``{name: value}``: a mapping, or ``'KEY=VALUE'`` strings like ``--set``."""
    from gsh_lab.cli.options import parse_set_options

    if values is None:
        return {}
    if isinstance(values, str):
        values = (values,)
    if isinstance(values, Mapping):
        out = {}
        for k, v in values.items():
            if not isinstance(k, str) or not k:
                raise InputError(f"set: parameter names must be text, got {k!r}", "set")
            out[k] = v if isinstance(v, str) else repr(v) if isinstance(v, float) else str(v)
        return out
    return parse_set_options(tuple(values))


def load(protocol):
    """A :class:`gsh_lab.protocol.schema.Protocol` from a path, the name of a shipped
    protocol, YAML text, a mapping (the YAML's content) or a Protocol (returned as is)."""
    from gsh_lab.protocol.parse import load_protocol, parse_protocol_data, parse_protocol_text
    from gsh_lab.protocol.schema import Protocol

    if isinstance(protocol, Protocol):
        return protocol
    if isinstance(protocol, Mapping):
        import yaml

        text = yaml.safe_dump(dict(protocol), sort_keys=False)
        return parse_protocol_data(dict(protocol), text, "<protocol mapping>", Path.cwd())
    if isinstance(protocol, Path):
        return load_protocol(protocol)
    if not isinstance(protocol, str):
        raise InputError(f"expected a path, a shipped protocol's name, YAML text or a mapping, "
                         f"got {type(protocol).__name__}", "protocol")
    if _is_text(protocol):
        return parse_protocol_text(protocol, "<protocol text>", Path.cwd())
    return load_protocol(protocol)


def _is_text(protocol) -> bool:
    """A protocol given as YAML text (not as a path or a shipped protocol's name)."""
    return isinstance(protocol, str) and (
        "\n" in protocol or (":" in protocol and not Path(protocol).exists()))


def command_line(protocol, output, params=None, overrides=None, level=None, method=None,
                 rtol=None) -> list[str]:
    """The ``gsh-lab run`` command that does what :func:`run` was asked (recorded in the
    file's ``command`` attribute); a protocol given as text or a mapping is named
    ``<protocol text>``/``<protocol mapping>`` (its text is in ``protocol_text``)."""
    if isinstance(protocol, Mapping):
        name = "<protocol mapping>"
    elif _is_text(protocol):
        name = "<protocol text>"
    else:
        name = str(getattr(protocol, "source", protocol))
    cmd = ["gsh-lab", "run", name, "-o", str(output)]
    if params is not None:
        cmd += ["--params", str(getattr(params, "name", params))]
    for k, v in (overrides or {}).items():
        cmd += ["--set", f"{k}={v}"]
    for flag, value in (("--level", level), ("--method", method), ("--rtol", rtol)):
        if value is not None:
            cmd += [flag, str(value)]
    return cmd


def run(protocol, *, params=None, set=None, level=None, method=None, rtol=None,  # noqa: A002
        output=None, overwrite: bool = False, progress=None) -> Result:
    """Run a protocol; returns its :class:`~gsh_lab.result.reader.Result`.

    Parameters
    ----------
    protocol : path, name of a shipped protocol (``"drained_triaxial"``), YAML text, or a
        mapping with the YAML's content.
    params : a parameter set (``"I"``, ``"II"``, ``"III"``, a YAML file); overrides the
        protocol's (``--params``).
    set : parameter overrides, ``{"B0": "1.5 GPa"}`` or ``["B0=1.5GPa"]`` (``--set``).
    level, method, rtol : as ``--level``, ``--method``, ``--rtol``.
    output : also write the result file there (what ``gsh-lab run ... -o output``
        writes); an existing file only with ``overwrite``. Without it the result stays in
        memory (``Result.save(path)`` writes it later).
    progress : called with each sample's name before it runs.

    A stage that breaks down is not an exception: its status and message say why
    (``result.status == "breakdown"``), as the command's exit code 1 does.
    """
    from gsh_lab.lab import run_scene
    from gsh_lab.result.reader import result_from_run
    from gsh_lab.scene.build import build_scene

    overrides = _overrides(set)
    if output is not None:  # before any computation, as gsh-lab run checks it
        from gsh_lab.fileio import check_writable

        output = Path(output)
        if output.exists() and not overwrite:
            raise InputError("output exists; pass overwrite=True to replace it", str(output))
        check_writable(output)
    prot = load(protocol)
    scene = build_scene(prot, params, overrides, level, method, rtol)
    result = run_scene(scene, progress)
    command = command_line(protocol if not hasattr(protocol, "source") else prot,
                           output if output is not None else "OUT.h5", params, overrides,
                           level, method, rtol)
    res = result_from_run(result, command)  # the file's bytes, built once in memory
    if output is not None:
        res.save(output, overwrite=overwrite)
        res.path = output
    return res


def sweep(sweep, output, *, jobs: int | None = None, seed: int | None = None,  # noqa: F811
          chunk: int | None = None, resume: bool = False, overwrite: bool = False,
          progress: bool = False, client=None) -> Sweep:
    """Run a sweep (a sweep file's path, its YAML text or a mapping; ``docs/sweep.md``)
    into the HDF5 file ``output``; returns the :class:`~gsh_lab.result.summary.Sweep`.

    ``jobs``: local worker processes (default every core); ``client``: a
    ``distributed.Client`` instead; ``seed``, ``chunk``, ``resume``, ``overwrite``: as
    the command's options; ``progress``: the progress line on stderr.
    Runs that break down or cannot be built are recorded with their reason (see
    ``Sweep.summary.failures()``), as with ``gsh-lab sweep``.
    """
    from gsh_lab.sweep.execute import run_sweep
    from gsh_lab.sweep.spec import load_sweep, parse_sweep_data

    if isinstance(sweep, Mapping):
        import yaml

        spec = parse_sweep_data(dict(sweep), yaml.safe_dump(dict(sweep), sort_keys=False),
                                "<sweep mapping>", Path.cwd(), seed)
    elif isinstance(sweep, str) and "\n" in sweep:
        from gsh_lab.yamlio import load_yaml_text

        spec = parse_sweep_data(load_yaml_text(sweep, "<sweep text>"), sweep, "<sweep text>",
                                Path.cwd(), seed)
    else:
        spec = load_sweep(sweep, seed=seed)
    if jobs is not None and jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}", "jobs")
    from gsh_lab.progress import SweepProgress

    run_sweep(spec, output, workers=jobs, client=client, resume=resume, overwrite=overwrite,
              progress=SweepProgress() if progress else None, chunk_size=chunk,
              command=f"gsh_lab.sweep({str(sweep)[:60]!r}, {str(output)!r})")
    return open_sweep(output)
