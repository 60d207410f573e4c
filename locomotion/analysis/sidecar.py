"""The annotation as JSON (what `annotate --json` prints and `--write` saves as FILE.clip.json),
and the reverse: a sidecar's fields, validated, as `annotate` overrides.

JSON units: seconds, metres (ground too), radians; contact ranges in frames, [start, end).
Feet are joint names (indices are accepted when reading).
"""
import json
import math
import os

from ..errors import LocomotionError
from .contacts import ranges

INFO_KEYS = ("file", "frames", "frame_time", "flight", "body_height")
NUMBER_KEYS = ("speed", "turn_rate", "direction", "cadence", "stride_length", "ground")
BLEND_KEYS = ("begin", "blend_end", "blend_begin", "end")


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

    def number(self, v, field):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(field, f"expected a finite number, found {json.dumps(v)[:40]}")
        return float(v)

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
        if not isinstance(v, dict) or set(v) != {"left", "right"}:
            self.fail("feet", 'expected {"left": [ankle, toe], "right": [ankle, toe]}')
        out = {}
        for s in ("left", "right"):
            if not isinstance(v[s], list) or len(v[s]) != 2:
                self.fail(f"feet.{s}", "expected [ankle, toe]")
            out[s] = tuple(self.joint(j, f"feet.{s}") for j in v[s])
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
        out = {k: (self.number(v[k], f"{field}.{k}") if k == "seam_error"
                   else self.time(v[k], f"{field}.{k}")) for k in keys}
        return out

    def read(self, obj):
        if not isinstance(obj, dict):
            self.fail("(top level)", "expected a JSON object")
        known = set(INFO_KEYS + NUMBER_KEYS) | {"feet", "contacts", "key_times", "cycle",
                                                "blend", "locomotion", "role", "units",
                                                "scale_to_m", "notifies"}
        for k in obj:
            if k not in known:
                self.fail(k, f"unknown field (known: {', '.join(sorted(known))})")
        if "frames" in obj and obj["frames"] != self.clip.num_frames:
            self.fail("frames", f"the sidecar is for {obj['frames']} frames, the clip has "
                      f"{self.clip.num_frames}")
        o = {}
        for k in NUMBER_KEYS:
            if k in obj:
                o[k] = self.number(obj[k], k)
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
    try:
        with open(path, encoding="utf-8") as f:
            obj = json.load(f)
    except json.JSONDecodeError as e:
        raise LocomotionError(f"{path}:{e.lineno}", f"not valid JSON: {e.msg}") from None
    return _Reader(path, clip).read(obj)
