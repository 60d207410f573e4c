"""The annotation as JSON (what `annotate --json` prints and `--write` saves as FILE.clip.json),
and the reverse: a sidecar's fields, validated, as `annotate` overrides.

JSON units: seconds, metres (ground too), radians; contact ranges in frames, [start, end).
Feet are joint names (indices are accepted when reading).
"""
import json
import os

from ..errors import LocomotionError
from ..model.skeleton import body_root
from ..validation import integer, load_json, number
from .contacts import ranges

INFO_KEYS = ("file", "frames", "frame_time", "flight", "body_height")
NUMBER_KEYS = ("speed", "turn_rate", "direction", "cadence", "stride_length", "ground")
BLEND_KEYS = ("begin", "blend_end", "blend_begin", "end")
NUMBER_BOUNDS = {"speed": {"low": 0.0}, "cadence": {"low": 0.0}, "stride_length": {"low": 0.0},
                 "ground": {"low": -1e3, "high": 1e3}}


def sidecar_path(path):
    return os.fspath(path) + ".clip.json"


def to_json(ann, clip, role=None, file=None, notifies=()):
    names = clip.skeleton.names
    out = {
        "file": file or clip.name, "frames": clip.num_frames, "frame_time": clip.frame_time,
        "feet": {s: [names[j] for j in ann.feet[s]] for s in ("left", "right")},
        "contacts": ranges(ann.contacts),
        "key_times": [[float(t) for t in row] for row in ann.key_times],
        "cycle": {"begin": ann.cycle[0], "end": ann.cycle[1], "seam_error": ann.cycle[2]},
        "speed": ann.speed, "turn_rate": ann.turn_rate, "direction": ann.direction,
        "cadence": ann.cadence, "stride_length": ann.stride_length,
        "locomotion": ann.locomotion, "ground": ann.ground * clip.scale_to_metres,
        "blend": dict(ann.blend), "flight": ann.flight, "body_height": ann.body_height,
    }
    if role is not None:
        out["role"] = role
    if notifies:      # the sidecar's own: detection cannot know them, --write keeps them
        out["notifies"] = [{"t": t, "name": name} for t, name in notifies]
    return out


class _Reader:
    """Validates one sidecar's fields; every error names the file and the field."""

    def __init__(self, path, clip):
        self.path, self.clip = os.fspath(path), clip

    def fail(self, field, what):
        raise LocomotionError(self.path, f"field '{field}': {what}")

    def number(self, v, field, low=None, high=None, low_open=False):
        try:
            return number(v, field, low, high, low_open, what="a number")
        except LocomotionError as e:
            self.fail(field, e.what)

    def time(self, v, field):
        """Clip-local seconds; up to twice the duration, as a loop's stride may cross the seam."""
        t = self.number(v, field)
        if not (-1e-9 <= t <= 2 * self.clip.duration + 1e-6):
            self.fail(field, f"{t} s is outside the clip (0 .. {self.clip.duration:.3f} s, or "
                      f"up to twice that for a loop's stride across the seam)")
        return t

    def joint(self, v, field):
        names = self.clip.skeleton.names
        if isinstance(v, str):
            if v not in names:
                self.fail(field, f"no joint named {v!r}")
            return names.index(v)
        if isinstance(v, int) and not isinstance(v, bool) and 0 <= v < len(names):
            return v
        self.fail(field, f"expected a joint name or index, found {json.dumps(v)[:40]}")

    def feet(self, v):
        """Two distinct joints per foot, the toe below the ankle on one chain, the feet on two
        different legs: chains below the body root (the hips) that part at it, and lower than
        it in the first frame."""
        if not isinstance(v, dict) or set(v) != {"left", "right"}:
            self.fail("feet", 'expected {"left": [ankle, toe], "right": [ankle, toe]}')
        out = {}
        sk = self.clip.skeleton
        names, root = sk.names, body_root(sk)
        first = self.clip.frames(0, 1).global_positions()[0]
        height = first[:, 1 if self.clip.up_axis == "Y" else 2]
        legs = {}
        for s in ("left", "right"):
            if not isinstance(v[s], list) or len(v[s]) != 2:
                self.fail(f"feet.{s}", "expected [ankle, toe]")
            ankle, toe = (self.joint(j, f"feet.{s}") for j in v[s])
            if toe == ankle or ankle not in _ancestors(sk.parents, toe):
                self.fail(f"feet.{s}", f"{names[toe]} is not below {names[ankle]} on its chain "
                          "(want [ankle, toe])")
            up = _ancestors(sk.parents, ankle)
            if root not in up or height[ankle] >= height[root] or height[toe] >= height[root]:
                self.fail(f"feet.{s}", f"{names[ankle]} is not on a leg (a chain below "
                          f"{names[root]}, lower than it)")
            legs[s] = up[up.index(root) - 1] if up.index(root) else ankle
            out[s] = (ankle, toe)
        if legs["left"] == legs["right"]:
            self.fail("feet", f"left and right are on one leg (both below {names[legs['left']]})")
        return out

    def contacts(self, v):
        if not isinstance(v, dict) or set(v) != {"left", "right"}:
            self.fail("contacts", 'expected {"left": [[start, end], ...], "right": [...]}')
        F = self.clip.num_frames
        for s in ("left", "right"):
            if not isinstance(v[s], list):
                self.fail(f"contacts.{s}", "expected a list of [start, end] frame ranges")
            for i, r in enumerate(v[s]):
                ok = (isinstance(r, list) and len(r) == 2
                      and all(isinstance(x, int) and not isinstance(x, bool) for x in r))
                if not ok or not (0 <= r[0] < r[1] <= F):
                    self.fail(f"contacts.{s}[{i}]", f"expected [start, end) frames with "
                              f"0 <= start < end <= {F}, found {json.dumps(r)[:40]}")
        return {s: [list(r) for r in v[s]] for s in ("left", "right")}

    def key_times(self, v):
        if not isinstance(v, list):
            self.fail("key_times", "expected a list of [t0, t1, t2, t3, t4] rows")
        rows = []
        for i, row in enumerate(v):
            if not isinstance(row, list) or len(row) != 5:
                self.fail(f"key_times[{i}]", "expected five times in seconds")
            r = [self.time(t, f"key_times[{i}]") for t in row]
            if not (r[0] < r[4] and all(r[0] <= t <= r[4] for t in r[1:4])):
                self.fail(f"key_times[{i}]", "times must lie between the two right-foot lifts")
            rows.append(r)
        return rows

    def timed(self, v, field, keys):
        if not isinstance(v, dict) or any(k not in v for k in keys):
            self.fail(field, f"expected an object with {', '.join(keys)}")
        out = {k: (self.number(v[k], f"{field}.{k}", low=0.0) if k == "seam_error"
                   else self.time(v[k], f"{field}.{k}")) for k in keys}
        begin, end = out[keys[0]], out["end"]
        # inside the clip: it starts in it and lasts at most the clip (a loop's may cross
        # the seam, so end may pass the duration), give or take a frame
        longest = self.clip.duration + self.clip.frame_time + 1e-6
        if not begin < end:
            self.fail(field, f"expected {keys[0]} < end, found {begin} and {end}")
        if begin > longest or end - begin > longest:
            self.fail(field, f"{begin}..{end} s is not inside the {self.clip.duration:.3f} s "
                      "clip (it must start in it and last at most as long)")
        return out

    def info(self, obj):
        """The informational fields: typed, and `frames` must be the clip's."""
        if "file" in obj and not isinstance(obj["file"], str):
            self.fail("file", f"expected a file name, found {json.dumps(obj['file'])[:40]}")
        if "frames" in obj:
            try:
                frames = integer(obj["frames"], "frames", 1)
            except LocomotionError as e:
                self.fail("frames", e.what)
            if frames != self.clip.num_frames:
                self.fail("frames", f"the sidecar is for {frames} frames, the clip has "
                          f"{self.clip.num_frames}")
        if "frame_time" in obj:
            self.number(obj["frame_time"], "frame_time", low=0.0, low_open=True)
        if "flight" in obj:
            self.number(obj["flight"], "flight", low=0.0, high=1.0)
        if "body_height" in obj:
            self.number(obj["body_height"], "body_height", low=0.0, low_open=True)

    def read(self, obj):
        if not isinstance(obj, dict):
            self.fail("(top level)", "expected a JSON object")
        known = set(INFO_KEYS + NUMBER_KEYS) | {"feet", "contacts", "key_times", "cycle",
                                                "blend", "locomotion", "role", "units",
                                                "scale_to_m", "notifies", "additive_reference"}
        for k in obj:
            if k not in known:
                self.fail(k, f"unknown field (known: {', '.join(sorted(known))})")
        self.info(obj)
        o = {}
        for k in NUMBER_KEYS:
            if k in obj:
                o[k] = self.number(obj[k], k, **NUMBER_BOUNDS.get(k, {}))
        for k in ("feet", "contacts", "key_times"):
            if k in obj:
                o[k] = getattr(self, k)(obj[k])
        if "cycle" in obj:
            c = self.timed(obj["cycle"], "cycle", ("begin", "end", "seam_error"))
            o["cycle"] = (c["begin"], c["end"], c["seam_error"])
        if "blend" in obj:
            b = self.timed(obj["blend"], "blend", BLEND_KEYS)
            if not all(b[x] <= b[y] for x, y in zip(BLEND_KEYS, BLEND_KEYS[1:])):
                self.fail("blend", "expected begin <= blend_end <= blend_begin <= end")
            o["blend"] = b
        if "locomotion" in obj:
            if not isinstance(obj["locomotion"], bool):
                self.fail("locomotion", "expected true or false")
            o["locomotion"] = obj["locomotion"]
        if "role" in obj:
            o["role"] = self.role(obj["role"])
        if "notifies" in obj:
            o["notifies"] = self.notifies(obj["notifies"])
        if "additive_reference" in obj:   # seconds: the frame an additive layer is relative to
            t = self.number(obj["additive_reference"], "additive_reference", 0.0)
            if t > self.clip.duration + 1e-9:
                self.fail("additive_reference", f"{t} s is past the clip's end "
                          f"({self.clip.duration:.3f} s)")
            o["additive_reference"] = t
        if "units" in obj:
            from ..model.clip import UNIT_SCALE
            if obj["units"] not in UNIT_SCALE:
                self.fail("units", f"{json.dumps(obj['units'])[:40]} is not one of "
                          f"{', '.join(UNIT_SCALE)}")
            o["units"] = obj["units"]
        if "scale_to_m" in obj:
            v = self.number(obj["scale_to_m"], "scale_to_m")
            if v <= 0 or "units" in obj:
                self.fail("scale_to_m", "expected a positive number, and no 'units' beside it")
            o["scale_to_m"] = v
        return o

    def notifies(self, v):
        """[{"t": s, "name": str}, ...] -> ((t, name), ...) sorted by time: named moments of
        the clip (a footstep sound, a hit) that the controller's `notify` event reports."""
        if not isinstance(v, list):
            self.fail("notifies", 'expected a list of {"t": seconds, "name": text}')
        out = []
        for i, n in enumerate(v):
            field = f"notifies[{i}]"
            if not isinstance(n, dict) or set(n) != {"t", "name"}:
                self.fail(field, 'expected {"t": seconds, "name": text} and nothing else')
            t = self.number(n["t"], f"{field}.t")
            if not 0.0 <= t <= self.clip.duration + 1e-9:
                self.fail(f"{field}.t", f"{t} s is outside the clip (0 .. "
                          f"{self.clip.duration:.3f} s)")
            if not isinstance(n["name"], str) or not n["name"].strip():
                self.fail(f"{field}.name", f"expected a non-empty name, found "
                          f"{json.dumps(n['name'])[:40]}")
            out.append((t, n["name"]))
        return tuple(sorted(out))

    def role(self, v):
        from .roles import ROLES
        if v is not None and v not in ROLES:
            self.fail("role", f"{json.dumps(v)[:40]} is not one of {', '.join(ROLES)} or null")
        return v


def _ancestors(parents, j):
    """[parent of j, its parent, ... the root] (j itself excluded)."""
    out = []
    while parents[j] >= 0:
        j = int(parents[j])
        out.append(j)
    return out


def apply_units(clip, overrides, manifest=None):
    """The raw clip read in the units a sidecar (first) or the manifest sets, if any."""
    for src in (overrides or {}, {"units": getattr(manifest, "units", None),
                                  "scale_to_m": getattr(manifest, "scale_to_m", None)}):
        if src.get("scale_to_m") is not None:
            return clip.with_units(scale_to_m=src["scale_to_m"])
        if src.get("units") is not None:
            return clip.with_units(units=src["units"])
    return clip


def read_beside(bvh_path, clip):
    """Overrides from the sidecar next to a BVH file (FILE.clip.json), {} when it has none."""
    side = sidecar_path(bvh_path)
    return read(side, clip) if os.path.exists(side) else {}


def read(path, clip):
    """Overrides from the sidecar at `path` for `clip` (LocomotionError on any bad field)."""
    path = os.fspath(path)
    return _Reader(path, clip).read(load_json(path))
