"""`inspect FILE [--json]`: skeleton and timing of a BVH file, in file units."""
from ..io import bvh
from . import print_json


def add_arguments(p):
    p.add_argument("file")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def summary(clip):
    sk = clip.skeleton
    return {"joints": sk.num_joints, "names": list(sk.names), "parents": [int(x) for x in sk.parents],
            "frames": clip.num_frames, "frame_time": clip.frame_time, "duration": clip.duration,
            "height": clip.height(), "units": clip.units, "scale_to_m": clip.scale_to_metres,
            "up_axis": clip.up_axis,
            "end_sites": sk.num_end_sites}


def run(args):
    clip, notes = bvh.read(args.file)
    bvh.warn_notes(args.file, notes)
    s = summary(clip)
    s["warnings"] = bvh.note_lines(args.file, notes)
    if args.json:
        print_json(s)
        return 0
    print(f"{args.file}: {s['joints']} joints, {s['end_sites']} end sites, {s['frames']} frames "
          f"at {1 / s['frame_time']:.1f} fps ({s['duration']:.2f} s)")
    print(f"height {s['height']:.3f} {s['units']} ({s['scale_to_m']:.6g} m per unit), "
          f"up axis {s['up_axis']}")
    for j, (n, p) in enumerate(zip(s["names"], s["parents"])):
        print(f"  {j:3d} {n:24s} parent {s['names'][p] if p >= 0 else '-'}")
    return 0
