"""Decision methods (the paper's Table 1 rows), registered by name in :data:`METHODS`."""

from mobo.control.methods.base import METHODS, Method, NLPResult, Program
from mobo.control.methods.goal import Goal
from mobo.control.methods.hierarchical import Hierarchical
from mobo.control.methods.iwgp import IWGP
from mobo.control.methods.scheduled import ScheduledIWGP
from mobo.control.methods.weighted import Weighted

#: The paper's four decision methods, in its Table 1 order (every table and default uses it).
PAPER_METHODS = ("weighted", "hierarchical", "iwgp", "goal")


def parse_methods(text: str) -> list[str]:
    """Comma-separated method names -> list, each checked against :data:`METHODS`.

    Raises:
        ConfigError: no name given.
        UnknownNameError: an unknown name (with "did you mean").

    """
    from mobo.exceptions import ConfigError

    names = [m.strip() for m in str(text).split(",") if m.strip()]
    if not names:
        raise ConfigError("methods", "give at least one method")
    for m in names:
        METHODS.get(m)
    return names


__all__ = ["IWGP", "METHODS", "PAPER_METHODS", "Goal", "Hierarchical", "Method", "NLPResult",
           "Program", "ScheduledIWGP", "Weighted", "parse_methods"]
