"""Decision methods (the paper's Table 1 rows), registered by name in :data:`METHODS`."""

from mobo.methods.base import METHODS, Method, NLPResult, Program
from mobo.methods.goal import Goal
from mobo.methods.hierarchical import Hierarchical
from mobo.methods.iwgp import IWGP
from mobo.methods.weighted import Weighted

__all__ = ["IWGP", "METHODS", "Goal", "Hierarchical", "Method", "NLPResult", "Program", "Weighted"]
