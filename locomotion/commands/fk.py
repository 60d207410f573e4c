"""`fk FILE --out P.npy [--end-sites]`: (F, J[+E], 3) float64 global positions, file units."""
import numpy as np

from ..fileio import atomic_path, check_output
from ..io import bvh
from . import print_json


def add_arguments(p):
    p.add_argument("file")
    p.add_argument("--out", required=True, help="output .npy path")
    p.add_argument("--end-sites", action="store_true", help="append end sites after the joints")
    p.add_argument("--json", action="store_true", help="print one JSON object: out, shape, units")


def run(args):
    check_output(args.out)
    clip = bvh.load(args.file)
    pos = clip.global_positions(end_sites=args.end_sites)
    with atomic_path(args.out, suffix=".npy") as tmp:
        with open(tmp, "wb") as f:   # a handle: np.save would add .npy to a device's name
            np.save(f, np.ascontiguousarray(pos, dtype=np.float64))
    if args.json:
        print_json({"out": args.out, "shape": list(pos.shape), "units": clip.units})
        return 0
    print(f"wrote {args.out}: {pos.shape[0]} frames x {pos.shape[1]} points")
    return 0
