"""`simulate --clips DIR --script SCRIPT.json --out TRACE.npz [--hz 60]
[--transition overlap|endpose|inertialize] [--no-footlock] [--machine MACHINE.json]
[--ground flat:H|slope:DEG[,YAW]|stairs:HEIGHT,DEPTH[,YAW]]`:
run the controller on a scripted input and write one trace row per fixed step
(see `locomotion.control.simulate` for the script and trace formats)."""
import numpy as np

from ..control.machine import MODES
from ..progress import Progress
from . import print_json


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
    p.add_argument("--json", action="store_true", help="print one JSON object summarising the run")
    p.add_argument("--ground", default=None, metavar="KIND:VALUES",
                   help="uneven ground: flat:H, slope:DEG[,YAW] (rising toward yaw, radians) or "
                        "stairs:HEIGHT,DEPTH[,YAW] (metres; default: the flat floor y = 0)")


def run(args):
    from ..control import simulate as sim
    from ..control.controller import Controller
    from ..control.machine import Machine
    from ..ground import parse
    from ..library import ClipLibrary

    from ..control.crowd import check_rate
    from ..fileio import check_output
    check_rate(args.hz, "--hz")
    check_output(args.out)
    ground = None if args.ground is None else parse(args.ground, "--ground")
    duration, events = sim.load_script(args.script)
    machine = Machine.load(args.machine)
    library = ClipLibrary.load(args.clips, set=args.set) if args.clips else ClipLibrary.builtin()
    ctrl = Controller(library, hz=args.hz, machine=machine, transition=args.transition,
                      footlock=not args.no_footlock, ground=ground)
    with Progress(round(duration * args.hz), "simulate") as bar:
        trace = sim.run(ctrl, duration, events, progress=bar)
    sim.save(trace, args.out)
    s = summary(trace, args.out, args.hz)
    if args.json:
        print_json(s)
        return 0
    J = trace["joints"].shape[1]
    print(f"wrote {args.out}: {s['steps']} steps at {args.hz:g} Hz, {J} joints, states seen: "
          f"{', '.join(s['states_visited'])}")
    return 0


def summary(trace, out, hz):
    """What --json prints: the run's size, the clips and states it went through (in order of
    first use), the root's path length and the feet's horizontal speed while the trace marks
    them in contact (null when it never does)."""
    from ..analysis.skate import trace_contact_speed
    T = len(trace["t"])
    clips = [c for step in trace["clips"].tolist() for c in step.split(">") if c]
    skate = trace_contact_speed(trace, horizontal=True).mean if T > 1 else float("nan")
    return {"out": str(out), "steps": T, "duration": T / hz, "hz": hz,
            "clips_used": list(dict.fromkeys(clips)),
            "states_visited": list(dict.fromkeys(trace["state"].tolist())),
            "distance_m": float(np.linalg.norm(np.diff(trace["root_pos"], axis=0), axis=1).sum()),
            "skate_cm_s": 100.0 * skate}
