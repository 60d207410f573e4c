"""`library.json`: an optional manifest in a clip folder, validated on load (every error names
the manifest and the field).

    {
      "roles":   {"walk": "my_walk.bvh"},           pin a role to a clip (file name or stem)
      "exclude": ["*_broken*.bvh"],                  clips left out (globs on file names)
      "units":   "asf",                              or "scale_to_m": 0.0254, for every clip
      "sets":    {"proud": ["*_proud_*.bvh"]}        named subsets by glob, loaded with set=
    }

Units from a clip's sidecar win over the manifest's; both win over detection.
"""
import fnmatch
import json
import math
import os
from dataclasses import dataclass, field

from .analysis.roles import ROLES
from .errors import LocomotionError
from .model.clip import UNIT_SCALE
from .validation import is_number, parse_json, read_text, shown

NAME = "library.json"
FIELDS = ("roles", "exclude", "units", "scale_to_m", "sets")


@dataclass(frozen=True)
class Manifest:
    path: str = ""
    roles: dict = field(default_factory=dict)     # role -> file name
    exclude: tuple = ()
    units: object = None                          # str | None
    scale_to_m: object = None                     # float | None
    sets: dict = field(default_factory=dict)      # name -> tuple of globs
    text: str = ""                                # the raw file, for the analysis cache key

    def select(self, files, set_name=None):
        """The files a load uses: not excluded, and in the named set when one is given."""
        names = [os.path.basename(f) for f in files]
        if set_name is not None and set_name not in self.sets:
            known = ", ".join(sorted(self.sets)) or "none defined"
            raise LocomotionError(self.path or "set", f"set {set_name!r}: no such set "
                                  f"(sets: {known})")
        keep = []
        for f, n in zip(files, names):
            if any(fnmatch.fnmatch(n, g) for g in self.exclude):
                continue
            if set_name is not None and not any(fnmatch.fnmatch(n, g)
                                                for g in self.sets[set_name]):
                continue
            keep.append(f)
        return keep

    def pinned(self, file_name):
        """Roles pinned to this file (by name or stem)."""
        stem = os.path.splitext(file_name)[0]
        return [r for r, f in self.roles.items() if f in (file_name, stem)]


def _fail(path, field_, what):
    raise LocomotionError(path, f"field '{field_}': {what}")


def _strings(path, v, field_):
    if not isinstance(v, list) or not all(isinstance(x, str) and x for x in v):
        _fail(path, field_, "expected a list of file-name globs (strings)")
    return tuple(v)


def read(folder, files):
    """The folder's manifest (an empty one when it has none), checked against its files."""
    path = os.path.join(os.fspath(folder), NAME)
    if not os.path.exists(path):
        return Manifest()
    text = read_text(path)
    obj = parse_json(text, path)
    if not isinstance(obj, dict):
        _fail(path, "(top level)", "expected a JSON object")
    for k in obj:
        if k not in FIELDS:
            _fail(path, k, f"unknown field (known: {', '.join(FIELDS)})")
    names = {os.path.basename(f) for f in files}
    stems = {os.path.splitext(n)[0] for n in names}
    roles = obj.get("roles", {})
    if not isinstance(roles, dict):
        _fail(path, "roles", 'expected {"role": "clip.bvh", ...}')
    for r, f in roles.items():
        if r not in ROLES:
            _fail(path, f"roles.{r}", f"not a role (roles: {', '.join(ROLES)})")
        if not isinstance(f, str) or (f not in names and f not in stems):
            _fail(path, f"roles.{r}", f"no clip {json.dumps(f)[:60]} in the folder")
    units = obj.get("units")
    if units is not None and units not in UNIT_SCALE:
        _fail(path, "units", f"{json.dumps(units)[:40]} is not one of {', '.join(UNIT_SCALE)}")
    scale = obj.get("scale_to_m")
    if scale is not None:
        if not is_number(scale) or not (math.isfinite(float(scale)) and scale > 0):
            _fail(path, "scale_to_m", f"expected a positive number, found {shown(scale)}")
        if units is not None:
            _fail(path, "scale_to_m", "give either units or scale_to_m, not both")
    sets = obj.get("sets", {})
    if not isinstance(sets, dict):
        _fail(path, "sets", 'expected {"name": ["glob", ...], ...}')
    sets = {k: _strings(path, v, f"sets.{k}") for k, v in sets.items()}
    for k, globs in sets.items():
        if not globs:
            _fail(path, f"sets.{k}", "an empty set")
    exclude = _strings(path, obj.get("exclude", []), "exclude")
    return Manifest(path, dict(roles), exclude, units,
                    None if scale is None else float(scale), sets, text)
