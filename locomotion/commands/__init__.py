"""One module per CLI command: `add_arguments(parser)` and `run(args) -> int`."""
import json
import math
import sys

import numpy as np


def _plain(obj):
    """JSON-safe copy: numpy scalars/arrays to Python, NaN/inf to null (JSON has no NaN)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def print_json(obj):
    json.dump(_plain(obj), sys.stdout, separators=(", ", ": "), allow_nan=False)
    sys.stdout.write("\n")
