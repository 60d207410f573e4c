"""`library DIR [--set NAME] [--json] [--audit [--plot OUT.png]]`: every clip of a folder with
its role (from features), direction class and features; mirrored clips that fill a missing role
say which clip they mirror, a synthesized idle says so; `warnings` lists clips that fit no role
or cannot loop, roles missing, ties. `--audit` runs the machine's transitions between the
roles present and measures each (see `locomotion/audit.py`). A progress bar goes to stderr
when it is a terminal."""
from ..library import ClipLibrary
from . import print_json


def add_arguments(p):
    p.add_argument("dir")
    p.add_argument("--set", metavar="NAME", help="load only this set of the folder's library.json")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--audit", action="store_true",
                   help="measure every transition of the state machine between the roles present")
    p.add_argument("--plot", metavar="OUT.png", help="with --audit: heat maps of the measures")
    p.add_argument("--machine", metavar="M.json", help="with --audit: this state machine")
    p.add_argument("--transition", choices=("overlap", "endpose", "inertialize"),
                   help="with --audit: use this mode for every transition")


def clip_summary(c):
    a = c.ann
    b, e, err = a.cycle
    return {"name": c.name, "file": c.file, "role": c.role, "mirrored_from": c.mirrored_from,
            "direction_class": c.direction_class, "loopable": c.loopable,
            "in_place": c.in_place, "synthesized": c.synthesized,
            "speed": a.speed, "turn_rate": a.turn_rate, "direction": a.direction,
            "cadence": a.cadence, "stride_length": a.stride_length, "locomotion": a.locomotion,
            "flight": a.flight, "bounce": a.bounce, "body_height": a.body_height,
            "frames": c.clip.num_frames, "duration": c.clip.duration,
            "strides": len(a.key_times),
            "cycle": {"begin": b, "end": e, "seam_error": err}, "blend": dict(a.blend)}


def _audit(args, lib):
    from ..audit import audit, plot, print_table
    from ..control.machine import Machine
    from ..fileio import check_output
    if args.plot is not None:
        check_output(args.plot, "--plot")
    machine = Machine.load(args.machine)
    result = audit(lib, machine.with_mode(args.transition) if args.transition else machine)
    if args.plot:
        plot(result, args.plot)
    if args.json:
        print_json(result)
    else:
        print_table(result)
    return 0


def run(args):
    for flag in ("plot", "machine", "transition"):
        if getattr(args, flag) is not None and not args.audit:
            from ..errors import LocomotionError
            raise LocomotionError(f"--{flag}", "needs --audit")
    lib = ClipLibrary.load(args.dir, set=args.set)
    if args.audit:
        return _audit(args, lib)
    clips = [clip_summary(c) for c in lib]
    if args.json:
        print_json({"clips": clips, "roles": dict(lib.roles), "warnings": lib.warnings,
                    "skeleton": {"joints": lib.skeleton.num_joints,
                                 "names": list(lib.skeleton.names)}})
        return 0
    print(f"{args.dir}: {len(clips)} clips, {lib.skeleton.num_joints}-joint skeleton")
    print(f"{'name':44s} {'role':14s} {'class':14s} {'speed':>6s} {'turn':>6s} {'dir':>6s} "
          f"{'cad':>5s} {'stride':>6s} {'flight':>6s}")
    for c in clips:
        name = c["name"] + (f"  (mirror of {c['mirrored_from']})" if c["mirrored_from"] else "")
        name += "  (synthesized)" if c["synthesized"] else "  (in place)" if c["in_place"] else ""
        star = "*" if lib.roles.get(c["role"]) == c["name"] else " "
        print(f"{name:44s} {(c['role'] or '-') + star:14s} {c['direction_class']:14s} "
              f"{c['speed']:6.2f} {c['turn_rate']:+6.2f} {c['direction']:+6.2f} "
              f"{c['cadence']:5.2f} {c['stride_length']:6.2f} {c['flight']:6.0%}"
              + ("" if c["loopable"] else "  one-shot"))
    print("roles (* above): " + ", ".join(f"{r} = {n}" for r, n in lib.roles.items()))
    for w in lib.warnings:
        print(f"warning: {w['clip'] or '-'}: {w['code']}: {w['message']}")
    return 0
