"""JSON records of evaluation results: plain JSON for numpy values, non-finite numbers and
paths (``eval.py --json`` and the result tables write through these)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def dump_json(path: Path, data: Any) -> Path:
    """Strict JSON (NaN -> null, ±inf -> "inf"/"-inf")."""
    path.write_text(json.dumps(jsonable(data), allow_nan=False, separators=(",", ":")) + "\n")
    return path


def jsonable(x: Any) -> Any:
    """``x`` as strict-JSON data: NaN becomes null, ±inf the strings "inf"/"-inf", paths
    strings, numpy scalars Python numbers (recursively through dicts, lists and tuples)."""
    if isinstance(x, float):
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "item") and callable(x.item):
        return jsonable(x.item())
    return x


__all__ = ["dump_json", "jsonable"]
