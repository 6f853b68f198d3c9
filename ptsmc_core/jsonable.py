"""One conversion of results to standard JSON values, used for every file the project writes.

Dataclasses, mappings, sequences and numpy values become plain dicts, lists, floats and ints;
a non-finite float (inf, nan) becomes ``None`` (JSON has neither); a path its string; anything
else its ``repr``.
"""
from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numpy as np


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON data (non-finite floats -> None)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, str) or value is None:
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    as_dict = getattr(value, "as_dict", None)  # the schema dataclasses (PTSMCParams, ...)
    if callable(as_dict):
        return jsonable(as_dict())
    return repr(value)
