"""BVH reader and writer.

`load(path)` reads any rotation order, 0-6 channels on any joint (position channels on a
non-root joint replace its offset), End Sites, CRLF, a UTF-8 BOM, tabs and blank lines. The
clip keeps the file's units and axes; the detected units and up axis ride along on the Clip
(`units`, `up_axis`, `scale_to_metres`) and nothing is rescaled here.
Every malformed input raises `BVHError` naming the file and the 1-based line.
"""
import math
import os

import numpy as np

from .. import quat
from ..errors import LocomotionError
from ..kernels.text import parse_rows
from ..model.clip import SCALED, UNIT_SCALE, Clip, body_extent
from ..validation import MAX_BVH_BYTES, read_bytes, warn
from ..model.skeleton import Skeleton, body_root  # noqa: F401 (re-exported: callers import it from here)

POSITION = ("Xposition", "Yposition", "Zposition")
ROTATION = ("Xrotation", "Yrotation", "Zrotation")
KEYWORDS = {"{", "}", "OFFSET", "CHANNELS", "JOINT", "End", "ROOT", "MOTION"}
HUMAN_EXTENT_M = (1.2, 2.0)   # an adult's bone length from ankle through the hips to the head joint


class BVHError(LocomotionError):
    def __init__(self, path, line, what):
        self.path, self.line, self.what = str(path), line, what
        super().__init__(f"{self.path}:{line}" if line else self.path, what)


class _Tokens:
    """Whitespace tokens of the HIERARCHY section with their 1-based line numbers."""

    def __init__(self, path, lines):
        self.path = path
        self.toks = []
        self.motion_line = None
        for n, line in enumerate(lines, 1):
            for t in line.split():
                self.toks.append((t, n))
                if t == "MOTION":
                    self.motion_line = n
                    return
        self.last_line = len(lines)

    def __bool__(self):
        return bool(self.toks)

    def error(self, line, what):
        return BVHError(self.path, line, what)

    def peek(self):
        return self.toks[0] if self.toks else (None, self.motion_line or getattr(self, "last_line", 1))

    def next(self, what):
        if not self.toks:
            _, line = self.peek()
            raise self.error(line, f"truncated hierarchy: expected {what}, found end of file")
        return self.toks.pop(0)

    def expect(self, word):
        tok, line = self.next(repr(word))
        if tok != word:
            raise self.error(line, f"expected {word!r}, found {tok!r}")
        return line

    def number(self, what):
        tok, line = self.next(what)
        try:
            v = float(tok)
        except ValueError:
            raise self.error(line, f"{what}: {tok!r} is not a number") from None
        if not math.isfinite(v):
            raise self.error(line, f"{what}: {tok!r} is not finite")
        return v


class _Hierarchy:
    def __init__(self):
        self.names, self.parents, self.offsets, self.channels = [], [], [], []
        self.site_parents, self.site_offsets = [], []


def _parse_joint(tk, h, name, name_line, parent):
    if name in h.names:
        raise tk.error(name_line, f"duplicate joint name {name!r}")
    j = len(h.names)
    h.names.append(name)
    h.parents.append(parent)
    h.offsets.append(None)
    h.channels.append(())
    open_line = tk.expect("{")
    while True:
        tok, line = tk.next(f"'}}' closing joint {name!r} (opened at line {open_line})")
        if tok == "OFFSET":
            h.offsets[j] = [tk.number(f"OFFSET of {name}") for _ in range(3)]
        elif tok == "CHANNELS":
            h.channels[j] = _parse_channels(tk, name, line)
        elif tok == "JOINT":
            child, cline = tk.next("a joint name")
            if child in KEYWORDS:
                raise tk.error(cline, f"JOINT without a name (found {child!r})")
            _parse_joint(tk, h, child, cline, j)
        elif tok == "End":
            tk.expect("Site")
            tk.expect("{")
            tk.expect("OFFSET")
            h.site_offsets.append([tk.number("End Site OFFSET") for _ in range(3)])
            h.site_parents.append(j)
            tk.expect("}")
        elif tok == "}":
            if h.offsets[j] is None:
                raise tk.error(line, f"joint {name!r} has no OFFSET")
            return
        elif tok == "MOTION":
            raise tk.error(line, f"truncated hierarchy: joint {name!r} (opened at line {open_line}) "
                                 "is not closed before MOTION")
        else:
            raise tk.error(line, f"unexpected {tok!r} in joint {name!r}")


def _parse_channels(tk, name, line):
    tok, nline = tk.next("a channel count")
    try:
        n = int(tok)
    except ValueError:
        raise tk.error(nline, f"CHANNELS of {name}: count {tok!r} is not an integer") from None
    if not 0 <= n <= 6:
        raise tk.error(nline, f"CHANNELS of {name}: count {n} is not between 0 and 6")
    chans = []
    while tk and tk.peek()[0] not in KEYWORDS:
        tok, cline = tk.next("a channel name")
        if tok not in POSITION + ROTATION:
            raise tk.error(cline, f"unknown channel {tok!r} in joint {name!r}")
        chans.append(tok)
    if len(chans) != n:
        raise tk.error(line, f"CHANNELS of {name} declares {n} channels but lists {len(chans)}")
    if len(set(chans)) != n:
        raise tk.error(line, f"CHANNELS of {name} repeats a channel")
    return tuple(chans)


def _header_value(lines, i, path, label):
    """Value after 'Frames:' / 'Frame Time:' on line i (0-based), with the label checked."""
    if i >= len(lines):
        raise BVHError(path, len(lines), f"missing '{label}' after MOTION")
    text = lines[i].strip()
    if not text.replace(" ", "").replace("\t", "").lower().startswith(label.replace(" ", "").lower()):
        raise BVHError(path, i + 1, f"expected '{label}', found {text[:40]!r}")
    return text.split(":", 1)[1].strip() if ":" in text else ""


def _motion(path, lines, start, n_channels):
    """Parse MOTION: lines[start] is the line after MOTION. Returns (frame_time, data (F, C),
    notes): rows after the declared count are ignored (exporters append keyframe indices, so
    the header is the contract) but noted, as (line, what)."""
    i = start
    while i < len(lines) and not lines[i].strip():
        i += 1
    frames_line = i + 1
    v = _header_value(lines, i, path, "Frames:")
    try:
        n_frames = int(v)
    except ValueError:
        raise BVHError(path, frames_line, f"Frames: {v!r} is not an integer") from None
    if n_frames < 1:
        raise BVHError(path, frames_line, f"Frames: {n_frames}, need at least one frame")
    i += 1
    v = _header_value(lines, i, path, "Frame Time:")
    try:
        frame_time = float(v)
    except ValueError:
        raise BVHError(path, i + 1, f"Frame Time: {v!r} is not a number") from None
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise BVHError(path, i + 1, f"Frame Time: {v} must be positive and finite")
    data = _bulk(lines, i + 1, n_frames, n_channels)
    if data is None:   # something unusual: the line-by-line reader names the culprit
        data = _rows_one_by_one(path, lines, i + 1, frames_line, n_frames, n_channels)
    rows = sum(1 for ln in lines[i + 1:] if ln.strip())
    notes = [] if rows == n_frames else [(frames_line, f"Frames: declares {n_frames} frames but "
                                          f"{rows} rows follow: the last {rows - n_frames} are "
                                          "ignored")]
    return frame_time, data, notes


def _bulk(lines, start, n_frames, n_channels):
    """The motion rows parsed in one pass over the block (`kernels.text`), or None when the
    block has anything the fast reader does not take (then the slow path decides)."""
    try:
        raw = "\n".join(lines[start:]).encode("ascii")
    except UnicodeEncodeError:
        return None
    data, _ = parse_rows(raw, n_frames, n_channels)
    return data


def _rows_one_by_one(path, lines, start, frames_line, n_frames, n_channels):
    """Rows one line at a time: every malformed row is found and named by its line."""
    rows = [(n + 1, ln) for n, ln in enumerate(lines[start:], start) if ln.strip()]
    if len(rows) < n_frames:
        raise BVHError(path, frames_line, f"Frames: declares {n_frames} frames but only {len(rows)} rows follow")
    rows = rows[:n_frames]  # trailing extra rows are ignored: exporters pad, the header is the contract
    split = [ln.split() for _, ln in rows]
    for (n, _), toks in zip(rows, split):
        if len(toks) != n_channels:
            raise BVHError(path, n, f"frame row has {len(toks)} values, the hierarchy has {n_channels} channels")
    flat = [t for toks in split for t in toks]
    try:
        data = np.array(flat, dtype=np.float64).reshape(n_frames, n_channels)
    except ValueError:
        data = None
    if data is None or not np.isfinite(data).all():
        for (n, _), toks in zip(rows, split):  # slow path: only to name the culprit's line
            for t in toks:
                try:
                    x = float(t)
                except ValueError:
                    raise BVHError(path, n, f"{t!r} is not a number") from None
                if not math.isfinite(x):
                    raise BVHError(path, n, f"{t!r} is not finite")
    return data


def _read_lines(path):
    try:
        raw = read_bytes(path, limit=MAX_BVH_BYTES)
    except LocomotionError as e:
        raise BVHError(path, 0, e.what) from None
    if not raw.strip():
        raise BVHError(path, 1, "empty file")
    if b"\0" in raw[:65536]:
        raise BVHError(path, 1, "binary file, not BVH text")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[:e.start].count(b"\n") + 1
        raise BVHError(path, line, "not UTF-8 text (binary file?)") from None
    return text.splitlines()


def _to_clip(path, h, frame_time, data, name):
    J = len(h.names)
    F = data.shape[0]
    offsets = np.array(h.offsets, dtype=np.float64)
    rotations = np.zeros((F, J, 4))
    rotations[..., 0] = 1.0
    translations = np.repeat(offsets[None], F, axis=0)
    col = 0
    for j, chans in enumerate(h.channels):
        cols = {c: col + k for k, c in enumerate(chans)}
        col += len(chans)
        for a, c in enumerate(POSITION):
            if c in cols:
                translations[:, j, a] = data[:, cols[c]]
        rot = [c for c in chans if c in ROTATION]
        if rot:
            angles = np.radians(data[:, [cols[c] for c in rot]])
            rotations[:, j] = quat.from_euler(angles, "".join(c[0] for c in rot))
    skel = Skeleton(tuple(h.names), np.array(h.parents), offsets, tuple(h.channels),
                    np.array(h.site_parents, dtype=np.int32), np.array(h.site_offsets).reshape(-1, 3))
    first = Clip(skel, rotations[:1], translations[:1], frame_time, name)  # detection reads frame 0
    up, units, scale = detect_axes_and_units(first)
    return Clip(skel, rotations, translations, frame_time, name, units, up, scale)


def _subtree(skeleton, j):
    inside = np.zeros(skeleton.num_joints, bool)
    inside[j] = True
    for k in range(j + 1, skeleton.num_joints):
        inside[k] = inside[skeleton.parents[k]]
    return np.flatnonzero(inside)


def _leaves(skeleton, joints):
    has_kids = np.zeros(skeleton.num_joints, bool)
    has_kids[skeleton.parents[1:]] = True
    return [int(j) for j in joints if not has_kids[j]]


def _bones(translations, chain):
    """Sum of bone lengths along a chain of joints (its first joint's own offset left out)."""
    return float(sum(np.linalg.norm(translations[j]) for j in chain[1:]))


def body_measure(skeleton, positions, translations):
    """(up, length) from one frame: `up` the unit vector from the feet to the head, `length`
    the bone length from the ankles through the hips to the head joint (pose-independent,
    ~1.55 m for an adult). None when the hips have no spine branch besides the legs.

    The spine is the hips' branch with the most joints; the others with two or more joints
    are legs, their leaves the feet. Up points from the feet to the spine's centre; the head
    is the spine's leaf furthest along it; an ankle ends the later of a leg's two longest
    bones. Joints only: end sites of a face or a prop may reach further than the body does."""
    b = body_root(skeleton)
    branches = [_subtree(skeleton, k) for k in skeleton.children(b)]
    if len(branches) < 3:
        return None
    spine = max(branches, key=len)
    legs = [br for br in branches if br is not spine and len(br) >= 2]
    feet = [j for br in legs for j in _leaves(skeleton, br)]
    if not feet:
        return None
    v = positions[spine].mean(axis=0) - positions[feet].mean(axis=0)
    n = float(np.linalg.norm(v))
    if not n > 0:
        return None
    up = v / n
    head = max(_leaves(skeleton, spine), key=lambda j: float(positions[j] @ up))
    leg_lengths = []
    for br in legs:
        leaf = min(_leaves(skeleton, br), key=lambda j: float(positions[j] @ up))
        chain = skeleton.chain(leaf, b)
        bones = np.array([np.linalg.norm(translations[j]) for j in chain])
        bones[0] = 0.0
        ankle = chain[int(np.sort(np.argsort(bones)[-2:])[1])] if len(chain) >= 3 else leaf
        leg_lengths.append(_bones(translations, skeleton.chain(ankle, b)))
    return up, float(np.mean(leg_lengths)) + _bones(translations, skeleton.chain(head, b))


def detect_axes_and_units(clip):
    """(up_axis, units, unit_scale). Up: Y or Z, whichever the body's feet-to-head direction
    is nearest (the wider extent when the hierarchy shows no spine). Units: of UNIT_SCALE,
    the one that makes the body's length (ankle to head joint, `body_measure`; the joints'
    extent along up without one) most human: log distance to the middle of HUMAN_EXTENT_M.
    When none lands inside that range, a plain scale to the middle (units "scaled")."""
    sk = clip.skeleton
    pos = clip.frames(0, 1).global_positions()[0]
    m = body_measure(sk, pos, clip.translations[0])
    if m is not None:
        up = "Y" if abs(m[0][1]) >= abs(m[0][2]) else "Z"
        h = m[1]
    else:
        ext = body_extent(clip)
        up = "Y" if ext[1] >= ext[2] else "Z"
        body = pos[body_root(sk):, 1 if up == "Y" else 2]
        h = float(body.max() - body.min())
    if not (h > 0 and math.isfinite(h)):
        return up, "m", 0.0
    lo, hi = HUMAN_EXTENT_M
    mid = math.sqrt(lo * hi)
    units = min(UNIT_SCALE, key=lambda u: abs(math.log(h * UNIT_SCALE[u] / mid)))
    if lo <= h * UNIT_SCALE[units] <= hi:
        return up, units, 0.0
    return up, SCALED, mid / h


def load(path, name=None):
    """Read a BVH file into a Clip (file units and axes; see Clip.to_metres_y_up); what `read`
    notes is issued as a LocomotionWarning (the CLI prints `warning: FILE:LINE: ...`)."""
    clip, notes = read(path, name)
    warn_notes(path, notes)
    return clip


def note_lines(path, notes):
    """The notes of `read` as "FILE:LINE: what" lines."""
    return [f"{path}:{line}: {what}" for line, what in notes]


def warn_notes(path, notes):
    for line, what in notes:
        warn(f"{path}:{line}", what)


def read(path, name=None):
    """(Clip, notes): notes are [(line, what)] of things read but not quite right (a frame
    count that disagrees with the rows); the line is 1-based, the path left out (a cached
    analysis keyed by content serves a copy of the file elsewhere)."""
    path = str(path)
    lines = _read_lines(path)
    tk = _Tokens(path, lines)
    first, line = tk.next("HIERARCHY")
    if first != "HIERARCHY":
        raise BVHError(path, line, f"expected 'HIERARCHY', found {first[:40]!r}")
    tk.expect("ROOT")
    root, rline = tk.next("a root joint name")
    if root in KEYWORDS:
        raise BVHError(path, rline, f"ROOT without a name (found {root!r})")
    h = _Hierarchy()
    _parse_joint(tk, h, root, rline, -1)
    tok, line = tk.next("MOTION")
    if tok == "}":
        raise BVHError(path, line, "unbalanced '}' after the root joint")
    if tok == "ROOT":
        raise BVHError(path, line, "more than one ROOT is not supported")
    if tok != "MOTION":
        raise BVHError(path, line, f"expected 'MOTION', found {tok!r}")
    n_channels = sum(len(c) for c in h.channels)
    frame_time, data, notes = _motion(path, lines, tk.motion_line, n_channels)
    stem = name or os.path.splitext(os.path.basename(path))[0]
    return _to_clip(path, h, frame_time, data, stem), notes


# ---------------------------------------------------------------- writer
def _write_channels(skeleton, j, moves):
    """The joint's own channel layout; a joint that has fewer than three rotation channels gets
    ZXY rotation channels added, so any rotation the clip holds can be written exactly, and a
    joint whose translation `moves` off its offset gets position channels."""
    chans = skeleton.channels[j] if skeleton.channels else ()
    if not chans:
        chans = POSITION + ("Zrotation", "Xrotation", "Yrotation") if j == 0 else ("Zrotation", "Xrotation", "Yrotation")
    rot = [c for c in chans if c in ROTATION]
    if len(rot) != 3:
        chans = tuple(c for c in chans if c in POSITION) + ("Zrotation", "Xrotation", "Yrotation")
    if moves and not any(c in POSITION for c in chans):
        chans = POSITION + tuple(chans)
    return tuple(chans)


def _num(x):
    """Fixed point, 8 decimals, trailing zeros trimmed: exact enough for a round trip in
    metres (5e-9) and never an exponent, which some BVH readers reject."""
    s = f"{x:.8f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def dumps(clip):
    """BVH text of a clip, in its own units and axes."""
    sk = clip.skeleton
    moves = np.abs(clip.translations - sk.offsets).max(axis=(0, 2)) > 0
    layout = [_write_channels(sk, j, moves[j]) for j in range(sk.num_joints)]
    sites = {}
    for e, p in enumerate(sk.site_parents):
        sites.setdefault(int(p), []).append(sk.site_offsets[e])
    out = ["HIERARCHY"]

    def fmt(v):
        return " ".join(map(_num, v))

    def emit(j, depth):
        ind = "\t" * depth
        out.append(f"{ind}{'ROOT' if j == 0 else 'JOINT'} {sk.names[j]}")
        out.append(f"{ind}{{")
        out.append(f"{ind}\tOFFSET {fmt(sk.offsets[j])}")
        out.append(f"{ind}\tCHANNELS {len(layout[j])} {' '.join(layout[j])}")
        for c in sk.children(j):
            emit(c, depth + 1)
        for off in sites.get(j, []):
            out.extend([f"{ind}\tEnd Site", f"{ind}\t{{", f"{ind}\t\tOFFSET {fmt(off)}", f"{ind}\t}}"])
        out.append(f"{ind}}}")

    emit(0, 0)
    cols = []
    for j, chans in enumerate(layout):
        rot = [c for c in chans if c in ROTATION]
        euler = np.degrees(quat.to_euler(clip.rotations[:, j], "".join(c[0] for c in rot)))
        # -180 and 180 are one angle: write 180, so the text does not hang on the last bit
        # of a libm's atan2 at the wrap
        euler = np.where(euler < -180.0 + 5e-9, euler + 360.0, euler)
        for c in chans:
            cols.append(clip.translations[:, j, POSITION.index(c)] if c in POSITION
                        else euler[:, rot.index(c)])
    data = np.stack(cols, axis=1) if cols else np.zeros((clip.num_frames, 0))
    out += ["MOTION", f"Frames: {clip.num_frames}", f"Frame Time: {clip.frame_time!r}"]
    out += [fmt(row) for row in data]
    return "\n".join(out) + "\n"


def save(clip, path):
    """Write atomically: a temporary file in the same folder, then rename."""
    from ..fileio import atomic_write_text
    atomic_write_text(path, dumps(clip))
