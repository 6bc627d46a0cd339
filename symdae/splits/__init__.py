"""Stiffness splits ``x' = S x + fbar(t, x, y)``: the split types, the strategies that build
them by name, and the splits that follow the solution.

Imports follow the data flow: model -> structure -> methods -> splits -> runtime.
"""

from symdae.splits.strategies import CANDIDATES, FOLLOWING, STRATEGIES, jacobian_parameter_derivative, make_split
from symdae.splits.tracking import split_at
from symdae.splits.types import Split, SplitKind, Tracking

__all__ = ["CANDIDATES", "FOLLOWING", "STRATEGIES", "Split", "SplitKind", "Tracking", "jacobian_parameter_derivative", "make_split", "split_at"]
