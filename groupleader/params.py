"""Parameters: one frozen dataclass per stage, paper defaults, each field citing its source.

Every parameter that changes a result is written to ``params.json`` beside the outputs
(:func:`to_dict`). Sections cited are of the method paper (seeds/000): "Towards robots reasoning
about group behavior of museum visitors: Leader detection and group tracking".
"""

from __future__ import annotations

import dataclasses
from typing import Any


def to_dict(params: Any) -> dict[str, Any]:
    """Plain dict of a (nested) params dataclass, tuples as lists, for JSON."""
    return dataclasses.asdict(params)


# --- stage parameters are added below this line, one dataclass each -----------------------
