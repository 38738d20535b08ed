"""How run descriptions, summaries and JSON messages are written."""

from __future__ import annotations

import json
from pathlib import PurePath

import numpy as np


def dumps(obj) -> str:
    """``obj`` as JSON with sorted keys (:func:`json_default` for the rest)."""
    return json.dumps(obj, sort_keys=True, default=json_default)


def json_default(o):
    """``json.dumps(default=...)`` for numpy scalars and arrays, tuples, paths,
    and typed records with a ``to_dict()`` (a run spec, a run summary)."""
    if callable(getattr(o, "to_dict", None)):
        return o.to_dict()
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, (tuple, np.ndarray)):
        return list(o)
    if isinstance(o, PurePath):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")
