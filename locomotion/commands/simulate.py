"""`simulate --clips DIR --script SCRIPT.json --out TRACE.npz [--hz 60]
[--transition overlap|endpose|inertialize] [--no-footlock] [--machine MACHINE.json]
[--ground flat:H|slope:DEG[,YAW]|stairs:HEIGHT,DEPTH[,YAW]]`:
run the controller on a scripted input and write one trace row per fixed step
(see `locomotion.control.simulate` for the script and trace formats)."""
from ..errors import LocomotionError
from ..control.machine import MODES


def add_arguments(p):
    p.add_argument("--clips", default=None, help="folder of BVH clips (default: the built-in assets)")
    p.add_argument("--set", default=None, metavar="NAME",
                   help="with --clips: load only this set of the folder's library.json")
    p.add_argument("--script", required=True, help='JSON {"duration": s, "events": [...]}')
    p.add_argument("--out", required=True, help="output trace .npz")
    p.add_argument("--hz", type=float, default=60.0, help="fixed step rate (default 60)")
    p.add_argument("--transition", choices=MODES, default=None,
                   help="use this mode for every transition (default: the machine's settings)")
    p.add_argument("--no-footlock", action="store_true", help="skip the foot-lock stage")
    p.add_argument("--machine", default=None, help="state machine JSON (default: the built-in one)")
    p.add_argument("--ground", default=None, metavar="KIND:VALUES",
                   help="uneven ground: flat:H, slope:DEG[,YAW] (rising toward yaw, radians) or "
                        "stairs:HEIGHT,DEPTH[,YAW] (metres; default: the flat floor y = 0)")


def run(args):
    from ..control import simulate as sim
    from ..control.controller import Controller
    from ..control.machine import Machine
    from ..ground import parse
    from ..library import ClipLibrary

    if not (1.0 <= args.hz <= 1000.0):
        raise LocomotionError("--hz", f"must be between 1 and 1000, got {args.hz:g}")
    ground = None if args.ground is None else parse(args.ground, "--ground")
    duration, events = sim.load_script(args.script)
    machine = Machine.load(args.machine)
    library = ClipLibrary.load(args.clips, set=args.set) if args.clips else ClipLibrary.builtin()
    ctrl = Controller(library, hz=args.hz, machine=machine, transition=args.transition,
                      footlock=not args.no_footlock, ground=ground)
    trace = sim.run(ctrl, duration, events)
    sim.save(trace, args.out)
    T, J = trace["joints"].shape[:2]
    states = list(dict.fromkeys(trace["state"].tolist()))
    print(f"wrote {args.out}: {T} steps at {args.hz:g} Hz, {J} joints, states seen: {', '.join(states)}")
    return 0
