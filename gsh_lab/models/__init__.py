"""Model levels: each level is one module fixing one set of equations.

``LEVELS`` maps a level name to its class, ordered from the least to the
richest model. See :mod:`gsh_lab.models.base` for the contract.
"""

from gsh_lab.models.dense_flow import DenseFlowLevel
from gsh_lab.models.hypoplastic import HypoplasticLevel
from gsh_lab.models.relaxational import RelaxationalLevel

LEVELS = {level.name: level for level in (HypoplasticLevel, RelaxationalLevel, DenseFlowLevel)}

__all__ = ["LEVELS", "DenseFlowLevel", "HypoplasticLevel", "RelaxationalLevel"]
