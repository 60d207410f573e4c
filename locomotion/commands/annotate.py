"""`annotate FILE [--json] [--write] [--plot OUT.png]`: contacts, key times, cycle, blend
windows and features of one clip. A sidecar FILE.clip.json, when present, overrides detection
field by field; `--write` saves the annotation as that sidecar (never next to read-only files
or the shared mocap folder)."""
import json
import os
import pathlib

from ..analysis import annotate as analysis
from ..analysis import sidecar
from ..analysis.plot import plot
from ..analysis.roles import classify
from ..errors import LocomotionError
from ..fileio import atomic_write_text, check_output
from ..io import bvh
from . import print_json

SHARED = (pathlib.Path(__file__).resolve().parents[3] / "shared").resolve()


def add_arguments(p):
    p.add_argument("file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--write", action="store_true", help="save the annotation as FILE.clip.json")
    p.add_argument("--plot", metavar="OUT.png", help="draw feet, contacts, key times and cycle")


def _check_writable(path, side):
    """Refuse to put a sidecar next to someone else's files: in the shared folder, in a folder
    that is not the user's own or has no write bit, on a read-only file system, or over a
    read-only sidecar. The clip's real folder counts (symlinks resolved), not the path given;
    root passes os.access everywhere, so the permission bits and owner decide."""
    real = pathlib.Path(path).resolve()
    folder = real.parent
    if SHARED.is_dir() and (real == SHARED or SHARED in real.parents):
        raise LocomotionError(path, f"refusing to write a sidecar into the shared, read-only "
                              f"folder {SHARED}: copy the clip to your own folder first")
    st = os.stat(folder)
    uid = os.geteuid() if hasattr(os, "geteuid") else st.st_uid
    read_only_fs = hasattr(os, "statvfs") and os.statvfs(folder).f_flag & os.ST_RDONLY
    if read_only_fs or not os.access(folder, os.W_OK) or not st.st_mode & 0o222 or (
            st.st_uid != uid and uid != 0 and not st.st_mode & 0o020):
        raise LocomotionError(path, f"refusing to write a sidecar: {folder} is read-only or "
                              "not yours: copy the clip to your own folder first")
    if os.path.lexists(side):
        real_side = os.path.realpath(side)
        if os.path.exists(real_side) and not os.stat(real_side).st_mode & 0o222:
            raise LocomotionError(side, "the sidecar is read-only: make it writable (chmod u+w) "
                                  "to replace it")


def _text(result, side_used):
    r = result
    lines = [f"{r['file']}: {r['frames']} frames at {1 / r['frame_time']:.1f} fps"
             + (" (sidecar overrides applied)" if side_used else ""),
             f"feet: left {' / '.join(r['feet']['left'])}, right {' / '.join(r['feet']['right'])}; "
             f"ground {r['ground']:.3f} m",
             f"role {r['role']}: speed {r['speed']:.2f} m/s, turn {r['turn_rate']:+.2f} rad/s, "
             f"direction {r['direction']:+.2f} rad, cadence {r['cadence']:.2f} steps/s, "
             f"stride {r['stride_length']:.2f} m, flight {r['flight']:.0%}"]
    for side in ("left", "right"):
        lines.append(f"{side} contacts (frames): "
                     + ", ".join(f"[{s}, {e})" for s, e in r["contacts"][side]))
    for row in r["key_times"]:
        lines.append("stride: " + " ".join(f"{t:.3f}" for t in row))
    c, b = r["cycle"], r["blend"]
    lines.append(f"cycle {c['begin']:.3f}-{c['end']:.3f} s, seam error {c['seam_error']:.3f} m")
    lines.append(f"blend: begin {b['begin']:.3f}, blend_end {b['blend_end']:.3f}, "
                 f"blend_begin {b['blend_begin']:.3f}, end {b['end']:.3f} s")
    return "\n".join(lines)


def run(args):
    clip = bvh.load(args.file)
    side = sidecar.sidecar_path(args.file)
    overrides = sidecar.read_beside(args.file, clip)
    clip = sidecar.apply_units(clip, overrides)
    if args.write:
        _check_writable(args.file, side)
    if args.plot is not None:
        check_output(args.plot, "--plot")
    ann = analysis(clip, overrides)
    role = overrides["role"] if "role" in overrides else classify(ann, clip.num_frames)
    result = sidecar.to_json(ann, clip, role=role, file=args.file,
                             notifies=overrides.get("notifies", ()))
    if args.plot:
        plot(clip, ann, args.plot)
    if args.write:
        atomic_write_text(side, json.dumps(result, indent=1) + "\n", where=side)
    if args.json:
        print_json(result)
    else:
        print(_text(result, bool(overrides)))
        if args.write:
            print(f"wrote {side}")
    return 0
