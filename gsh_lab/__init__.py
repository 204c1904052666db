"""gsh-lab: a command-line virtual laboratory for granular media.

Pipeline (one subpackage each): ``protocol`` (YAML -> typed objects) ->
``scene`` (controls, stages, events) -> ``models`` (the equations of each
model level) -> ``solver`` (integration) -> ``result`` (HDF5, plots) ->
``cli`` (thin click commands). ``gsh_lab.lab`` strings them together.

Importing this package is cheap (no numpy); heavy modules load on use.
"""

__version__ = "0.1.0"
