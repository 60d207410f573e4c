"""`profile --characters 1,100,1000,10000 --frames 600 [--threads T] [--clips DIR]
[--machine M.json] [--json] [--plot OUT.png]`: frame times of a Crowd of N characters on
seeded random input (starts, stops, turns, runs), per stage, for each N; the characters that
fit in a 60 Hz frame, the bytes of per-character state, the scaling exponent of cost against
N, the Python time outside numba kernels, and the same pipeline in plain numpy (numpy_ratio).
How each figure is measured: locomotion/bench/profile.py. A progress bar goes to stderr when
stderr is a terminal."""

from ..errors import LocomotionError
from . import print_json

MAX_CHARACTERS = 1_000_000
MAX_FRAMES = 100_000
STAGE_LABELS = {"input_machine": "input + machine", "sample": "sample", "blend": "blend",
                "inertialize": "inertialize", "connect": "connect", "layers": "layers + look-at",
                "fk": "fk",
                "foot_lock": "foot lock", "total": "total"}


def add_arguments(p):
    p.add_argument("--characters", default="1,100,1000,10000",
                   help="comma-separated crowd sizes (default 1,100,1000,10000)")
    p.add_argument("--frames", default="600", help="steps recorded per crowd size (default 600)")
    p.add_argument("--threads", default=None, help="numba threads for the crowd (default: numba's)")
    p.add_argument("--clips", default=None, help="folder of BVH clips (default: the built-in assets)")
    p.add_argument("--machine", default=None, help="state machine JSON (default: the built-in one)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="OUT.png", help="draw the per-stage breakdown and cost vs N")


def _whole(text, field, low, high):
    try:
        v = int(text.strip())
    except ValueError:
        v = None
    if v is None or not low <= v <= high or text.strip() != str(v):
        raise LocomotionError(field, f"must be a whole number from {low} to {high}, got {text!r}")
    return v


def parse_characters(text):
    """[N, ...] from '1,100,1000': whole numbers >= 1, each once."""
    parts = text.split(",")
    out = []
    for part in parts:
        n = _whole(part, "--characters", 1, MAX_CHARACTERS) if part.strip() else None
        if n is None:
            raise LocomotionError("--characters", f"must be comma-separated crowd sizes such as "
                                  f"1,100,1000, got {text!r}")
        if n in out:
            raise LocomotionError("--characters", f"{n} is listed twice")
        out.append(n)
    return out


def _threads(text):
    if text is None:
        return None
    import numba
    return _whole(text, "--threads", 1, numba.config.NUMBA_NUM_THREADS)


def run(args):
    from ..bench.profile import profile
    from ..control.machine import Machine
    from ..library import ClipLibrary
    characters = parse_characters(args.characters)
    frames = _whole(args.frames, "--frames", 1, MAX_FRAMES)
    threads = _threads(args.threads)
    if args.plot is not None:   # fail before minutes of profiling, not after
        from ..bench.profile_plot import check_matplotlib
        from ..fileio import check_output
        check_matplotlib()
        check_output(args.plot, "--plot")
    machine = Machine.load(args.machine)
    library = ClipLibrary.load(args.clips) if args.clips else ClipLibrary.builtin()
    result = profile(library, characters, frames, threads, machine)
    if args.plot:
        from ..bench.profile_plot import plot
        plot(result, args.plot)
    if args.json:
        print_json(result)
    else:
        print("\n".join(text_lines(result)))
        if args.plot:
            print(f"wrote {args.plot}")
    return 0


def _fmt(x, unit=""):
    return "-" if x is None else f"{x:.3g}{unit}"


def text_lines(result):
    rs = result["results"]
    lines = [f"profile: Crowd on {result['joints']} joints, seeded random input (starts, stops, "
             f"turns, runs), {rs[0]['frames']} frames per N, threads {rs[0]['threads']}",
             "",
             f"{'N':>7} {'frame ms p50':>12} {'p95':>7} {'p99':>7} {'max':>7} "
             f"{'us/char p50':>11} {'p99':>7} {'fit 60Hz':>9} {'B/char':>7} {'py ms':>6}"]
    for r in rs:
        f, c = r["frame_ms"], r["per_character_frame_us"]
        lines.append(f"{r['characters']:>7} {f['p50']:>12.3f} {f['p95']:>7.3f} {f['p99']:>7.3f} "
                     f"{f['max']:>7.3f} {c['p50']:>11.3f} {c['p99']:>7.3f} "
                     f"{r['sustainable_at_60hz']:>9} {r['bytes_per_character']:>7} "
                     f"{r['outside_kernels_ms']['p50']:>6.3f}")
    lines += ["", "per stage, p50 per frame (us) / per character-frame (us); p99 per frame:",
              f"{'stage':>16} " + " ".join(f"{'N=' + str(r['characters']):>26}" for r in rs)]
    for s, label in STAGE_LABELS.items():
        cells = []
        for r in rs:
            st = r["stages"][s]
            cells.append(f"{st['frame_us']['p50']:>9.1f} /{st['per_character_frame_us']['p50']:>7.3f}"
                         f" p99 {st['frame_us']['p99']:>5.0f}")
        lines.append(f"{label:>16} " + " ".join(f"{c:>26}" for c in cells))
    at = result["numpy_ratio_characters"]
    ref = next(r for r in rs if r["characters"] == at)
    lines += ["",
              f"scaling exponent (log p50 frame time vs log N): {_fmt(result['scaling_exponent'])}",
              f"numpy_ratio at N={at}: {_fmt(result['numpy_ratio'])} (plain numpy "
              f"{ref['numpy_pipeline_ms']:.2f} ms / numba {ref['numba_pipeline_ms']:.3f} ms per "
              f"frame, sums of per-stage p50s of {', '.join(result['numpy_ratio_stages'])}; "
              "foot lock left out)",
              f"python outside kernels (py ms above, p50 per step): "
              f"{result['outside_kernels_method']}",
              "fit 60Hz: characters a 16.7 ms frame holds at that N's p50 cost per character"]
    return lines
