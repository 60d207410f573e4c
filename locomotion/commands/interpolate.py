"""`interpolate A.bvh B.bvh [C.bvh ...] (--weights W,W[,...] | --schedule "t:W,W;t:W,W")
--duration S --out TRACE.npz [--hz 60] [--align keys|dtw] [--sync auto|all|downs]`:
blend synchronised cycles of the clips and write one trace row per fixed step, in the format
of `simulate` (with `weights` holding one column per clip, normalised to sum 1).

`--schedule` gives weights at times (seconds); between two entries they change linearly, before
the first and after the last they hold. `--align dtw` time-aligns every clip after the first
to it by dynamic time warping instead of by key times (the first still needs key times)."""
import numpy as np

from ..blend.nway import check_weights
from ..errors import LocomotionError
from ..fileio import atomic_path, check_output
from ..validation import number
from ..io import bvh
from ..progress import Progress
from . import print_json

ALIGN = ("keys", "dtw")
SYNC = ("auto", "all", "downs")


def add_arguments(p):
    p.add_argument("files", nargs="+", metavar="CLIP.bvh", help="two or more clips sharing a skeleton")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--weights", help="one weight per clip, e.g. 0.5,0.5 (normalised to sum 1)")
    g.add_argument("--schedule", help='weights over time, e.g. "0:1,0;5:0,1" (linear between)')
    p.add_argument("--duration", type=float, required=True, help="seconds to play")
    p.add_argument("--out", required=True, help="output trace .npz")
    p.add_argument("--hz", type=float, default=60.0, help="fixed step rate (default 60)")
    p.add_argument("--align", choices=ALIGN, default="keys", help="time alignment (default keys)")
    p.add_argument("--sync", choices=SYNC, default="auto",
                   help="key events to synchronise (default auto: all four, or the foot-downs "
                        "when the clips order them differently, as walk and run do)")
    p.add_argument("--json", action="store_true", help="print one JSON object: out, steps, weights")


def parse_weights(text, count, where="--weights"):
    """'0.5,0.5' -> (count,) float64 summing to 1."""
    try:
        w = [float(x) for x in text.split(",")]
    except ValueError:
        raise LocomotionError(where, f"{text!r} is not a comma-separated list of numbers") from None
    return check_weights(w, count, where)


def parse_schedule(text, count):
    """'0:1,0;5:0,1' -> times (E,) increasing, weights (E, count) rows summing to 1."""
    times, rows = [], []
    for i, entry in enumerate(e for e in text.split(";") if e.strip()):
        where = f"--schedule[{i}]"
        t, sep, ws = entry.partition(":")
        try:
            t = float(t)
        except ValueError:
            raise LocomotionError(where, f"{entry.strip()!r}: want TIME:W,W,...") from None
        if not sep or not np.isfinite(t) or t < 0:
            raise LocomotionError(where, f"{entry.strip()!r}: want TIME:W,W,... with TIME >= 0")
        if times and t <= times[-1]:
            raise LocomotionError(where, f"time {t:g} is not after {times[-1]:g}")
        times.append(t)
        rows.append(parse_weights(ws, count, where))
    if not times:
        raise LocomotionError("--schedule", "no entries")
    return np.array(times), np.array(rows)


def weights_at(times, rows, t):
    """Schedule weights at time t: linear between entries, held outside them."""
    return np.array([np.interp(t, times, rows[:, k]) for k in range(rows.shape[1])])


def load_clips(files):
    """LibraryClips (metres, Y-up, annotated; FILE.clip.json sidecars apply) of the files, after
    checking they share one skeleton."""
    import pathlib

    from ..analysis import sidecar
    from ..library import make_clip
    raw = [bvh.load(f) for f in files]
    for f, c in zip(files[1:], raw[1:]):
        why = raw[0].skeleton.same_topology(c.skeleton)
        if why:
            raise LocomotionError(f, f"does not share {files[0]}'s skeleton: {why}")
    clips = []
    for f, c in zip(files, raw):
        m = c.to_metres_y_up()
        clips.append(make_clip(pathlib.Path(f).stem, f, m, sidecar.read_beside(f, m)))
    return clips


def run(args):
    from ..blend.interp import BlendSet
    if len(args.files) < 2:
        raise LocomotionError("files", "interpolate needs at least two clips")
    from ..control.crowd import check_rate
    from ..control.simulate import check_work
    check_rate(args.hz, "--hz")
    number(args.duration, "--duration", 0.0, 3600.0, low_open=True, what="a time in seconds")
    K = len(args.files)
    check_output(args.out)
    if args.weights is not None:
        schedule = np.zeros(1), parse_weights(args.weights, K)[None]
    else:
        schedule = parse_schedule(args.schedule, K)
    clips = load_clips(args.files)
    check_work(args.duration, args.hz, clips[0].clip.skeleton.num_joints, K, "--duration")
    for f, lc in zip(args.files, clips):
        if len(lc.ann.key_times) == 0 and (args.align == "keys" or lc is clips[0]):
            raise LocomotionError(f, "no detectable key times (no full stride: R lift, R down, "
                                  "L lift, L down, R lift)")
    align = "keys" if args.align == "keys" else ["keys"] + ["dtw"] * (K - 1)
    blend = BlendSet.from_library(clips, sync=args.sync, align=align, free_idle=False)
    with Progress(round(args.duration * args.hz), "interpolate") as bar:
        trace = play(blend, schedule, args.duration, args.hz, bar)
    with atomic_path(args.out, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **trace)
    T = len(trace["t"])
    if args.json:
        print_json({"out": args.out, "steps": T, "weights": weights_summary(schedule)})
        return 0
    speed = np.linalg.norm(np.diff(trace["root_pos"][:, [0, 2]], axis=0), axis=1).sum() / max(
        trace["t"][-1] - trace["t"][0], 1e-9)
    print(f"wrote {args.out}: {T} steps at {args.hz:g} Hz, {K} clips, "
          f"{blend.knot_t.shape[1] - 1} synchronised segments per cycle, mean speed {speed:.2f} m/s")
    return 0


def weights_summary(schedule):
    """The weights as given: one list per clip when fixed, else the schedule's entries."""
    times, rows = schedule
    if len(times) == 1:
        return rows[0].tolist()
    return [{"t": float(t), "weights": w.tolist()} for t, w in zip(times, rows)]


def play(blend, schedule, duration, hz, progress=None):
    """Step one character through the schedule; the trace dict (the `simulate` format).
    `progress`: a `locomotion.progress.Progress` ticked once per step."""
    from ..kernels.fk import fk_into
    dt = 1.0 / hz
    T = max(int(round(duration * hz)), 1)
    K, J = len(blend.names), blend.skeleton.num_joints
    tr = {"t": (np.arange(T) + 1) * dt, "root_pos": np.zeros((T, 3)), "root_yaw": np.zeros(T),
          "joints": np.zeros((T, J, 3)), "weights": np.zeros((T, K)),
          "contacts": np.zeros((T, 2), bool)}
    state = blend.new_state(1, weights_at(*schedule, 0.0))
    rot_ws, clips = np.empty((1, J, 4)), []
    for k in range(T):
        w = weights_at(*schedule, tr["t"][k])
        blend.step(state, w, dt)
        fk_into(rot_ws, tr["joints"][k:k + 1], state.rot, state.pos, blend.skeleton.parents)
        tr["root_pos"][k], tr["root_yaw"][k] = state.root_pos[0], state.root_yaw[0]
        tr["weights"][k], tr["contacts"][k] = w, state.contacts[0]
        clips.append("+".join(n for n, x in zip(blend.names, w) if x > 0))
        if progress is not None:
            progress.tick()
    names = blend.skeleton.names
    tr["joint_names"] = np.array(names, dtype=f"<U{max(len(n) for n in names)}")
    tr["state"] = np.full(T, "interpolate")
    tr["clips"] = np.array(clips, dtype=f"<U{max(len(c) for c in clips)}")
    tr["feet"] = np.array(blend.feet, np.int64)
    tr["height"] = np.array(float(blend.cycles[0].source.ann.body_height))
    return tr
