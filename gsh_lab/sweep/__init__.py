"""Batch sweeps (``gsh-lab sweep``; ``docs/sweep.md``): :mod:`~gsh_lab.sweep.spec` (the
sweep file), :mod:`~gsh_lab.sweep.run` (one run), :mod:`~gsh_lab.sweep.tree` (runs as
columns, the file's writer), :mod:`~gsh_lab.sweep.execute` (workers, journal); reading
is :mod:`gsh_lab.result.sweepfile` (re-exported). ``run_sweep(load_sweep("sweeps/
grid_drained_triaxial.yaml"), "grid.h5")``; ``read_run("grid.h5", "0003")["runs/dense/
stages/00_shear/q"].data``."""

from gsh_lab.result.sweepfile import read_run, read_run_result, read_summary
from gsh_lab.sweep.execute import SweepInterrupted, run_sweep
from gsh_lab.sweep.spec import load_sweep, parse_sweep_data

__all__ = ["SweepInterrupted", "load_sweep", "parse_sweep_data", "read_run", "read_run_result",
           "read_summary", "run_sweep"]


class _CallableModule(type(__import__("sys"))):
    """``gsh_lab.sweep(...)`` runs a sweep (:func:`gsh_lab.api.sweep`): the API's function
    and this subpackage share the name, so the subpackage is callable."""

    def __call__(self, *args, **kwargs):
        from gsh_lab.api import sweep

        return sweep(*args, **kwargs)


__import__("sys").modules[__name__].__class__ = _CallableModule
