"""`library DIR [--json]`: every clip of a folder with its role (from features) and features;
mirrored clips that fill a missing role say which clip they mirror. Progress goes to stderr
for folders of PROGRESS_FROM files or more."""
import os

from ..library import ClipLibrary
from . import print_json

PROGRESS_FROM = 10


def add_arguments(p):
    p.add_argument("dir")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def clip_summary(c):
    a = c.ann
    b, e, err = a.cycle
    return {"name": c.name, "file": c.file, "role": c.role, "mirrored_from": c.mirrored_from,
            "speed": a.speed, "turn_rate": a.turn_rate, "direction": a.direction,
            "cadence": a.cadence, "stride_length": a.stride_length, "locomotion": a.locomotion,
            "flight": a.flight, "frames": c.clip.num_frames, "duration": c.clip.duration,
            "strides": len(a.key_times),
            "cycle": {"begin": b, "end": e, "seam_error": err}, "blend": dict(a.blend)}


def run(args):
    n = sum(1 for f in os.listdir(args.dir) if f.lower().endswith(".bvh")) \
        if os.path.isdir(args.dir) else 0
    lib = ClipLibrary.load(args.dir, progress=n >= PROGRESS_FROM)
    clips = [clip_summary(c) for c in lib]
    if args.json:
        print_json({"clips": clips, "roles": dict(lib.roles),
                    "skeleton": {"joints": lib.skeleton.num_joints,
                                 "names": list(lib.skeleton.names)}})
        return 0
    print(f"{args.dir}: {len(clips)} clips, {lib.skeleton.num_joints}-joint skeleton")
    print(f"{'name':44s} {'role':12s} {'speed':>6s} {'turn':>6s} {'dir':>6s} {'cad':>5s} "
          f"{'stride':>6s} {'flight':>6s}")
    for c in clips:
        name = c["name"] + (f"  (mirror of {c['mirrored_from']})" if c["mirrored_from"] else "")
        star = "*" if lib.roles.get(c["role"]) == c["name"] else " "
        print(f"{name:44s} {(c['role'] or '-') + star:12s} {c['speed']:6.2f} "
              f"{c['turn_rate']:+6.2f} {c['direction']:+6.2f} {c['cadence']:5.2f} "
              f"{c['stride_length']:6.2f} {c['flight']:6.0%}")
    print("roles (* above): " + ", ".join(f"{r} = {n}" for r, n in lib.roles.items()))
    return 0
