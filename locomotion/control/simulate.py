"""Scripted runs: a timed list of inputs drives a Controller, one trace row per fixed step.

Script (JSON): {"duration": s, "events": [{"t": s, "move": [x, z], "run": bool}, ...]}; each
event holds until the next. Optional per event: "facing" (yaw, rad: strafe / walk back) and
"queue" (a clip name or role to play next, as a click in the demo does).

Trace (`run` returns a dict, `save` writes it as .npz), per step after it ran:
t (T,) s, root_pos (T, 3) m, root_yaw (T,) rad, joints (T, J, 3) world metres Y up,
joint_names (J,), state (T,) str, clips (T,) str ("walk" or "walk>run" while blending),
weights (T, 2) of the two slots, contacts (T, 2) bool (left, right): the feet foot locking
holds locked (the clip's contact labels with --no-footlock; `Controller.contacts`), feet (2,)
ankle joint indices (left, right), height () m.
"""
import numpy as np

from ..errors import LocomotionError
from ..fileio import atomic_path
from ..validation import boolean, load_json, number, text, vector
from .controller import MAX_MOVE, Input

MAX_DURATION_S = 24 * 3600.0
MAX_WORK_BYTES = 2 << 30   # a trace held in memory and written: refused beyond this
EVENT_KEYS = ("t", "move", "run", "facing", "queue")


def parse_script(data):
    """Validated (duration, [(t, Input, queue_or_None)]) from a script object."""
    if not isinstance(data, dict):
        raise LocomotionError("script", "must be a JSON object with duration and events")
    for k in data:
        if k not in ("duration", "events"):
            raise LocomotionError(k, "unknown field (allowed: duration, events)")
    if "duration" not in data:
        raise LocomotionError("duration", "missing")
    duration = number(data["duration"], "duration", 0.0, MAX_DURATION_S, low_open=True,
                      what="a time in seconds")
    events = data.get("events", [])
    if not isinstance(events, list):
        raise LocomotionError("events", "must be a list")
    out, last = [], 0.0
    for i, e in enumerate(events):
        f = f"events[{i}]"
        if not isinstance(e, dict):
            raise LocomotionError(f, "must be an object with t, move, run")
        for k in e:
            if k not in EVENT_KEYS:
                raise LocomotionError(f"{f}.{k}", f"unknown field (allowed: {', '.join(EVENT_KEYS)})")
        if "t" not in e:
            raise LocomotionError(f"{f}.t", "missing")
        t = number(e["t"], f"{f}.t", 0.0, duration)
        if t < last:
            raise LocomotionError(f"{f}.t", f"events must be in time order ({t:g} < {last:g})")
        last = t
        x, z = vector(e.get("move", [0.0, 0.0]), 2, f"{f}.move", MAX_MOVE, "[x, z]")
        run = boolean(e.get("run", False), f"{f}.run")
        facing = number(e["facing"], f"{f}.facing") if e.get("facing") is not None else None
        queue = e.get("queue")
        if queue is not None:
            text(queue, f"{f}.queue", "a clip name or role")
        out.append((t, Input((x, z), run, facing), queue))
    return duration, out


def load_script(path):
    return parse_script(load_json(path))


def trace_bytes(steps, joints, clips=2):
    """Bytes of a trace of `steps` rows (held in memory, then about as much written)."""
    row = 8 * (1 + 3 + 1 + 3 * joints + clips) + 2 + 3 * 32
    return steps * row


def check_work(duration, hz, joints, clips=2, where="duration"):
    """The number of steps a run of `duration` s at `hz` takes, after refusing a run shorter
    than one step or one whose trace would pass MAX_WORK_BYTES (the figure and a hint)."""
    steps = int(round(duration * hz))
    if steps < 1:
        raise LocomotionError(where, f"{duration:g} s is shorter than one step at {hz:g} Hz "
                              f"({1 / hz:.4g} s)")
    need = trace_bytes(steps, joints, clips)
    if need > MAX_WORK_BYTES:
        raise LocomotionError(where, f"{duration:g} s at {hz:g} Hz is {steps} steps, a trace of "
                              f"{need / 2**30:.1f} GB, more than the {MAX_WORK_BYTES >> 30} GB "
                              "limit: lower --hz or shorten the script")
    return steps


def check_queues(controller, events):
    """Unknown clip or role names fail before anything runs, naming the event."""
    for i, (_, _, q) in enumerate(events):
        if q is not None:
            controller.store.find(q, f"events[{i}].queue")


def run(controller, duration, events, progress=None):
    """Step the controller through a script; returns the trace dict (see module doc).
    `progress`: a `locomotion.progress.Progress` ticked once per step."""
    check_queues(controller, events)
    dt = controller.dt
    J = controller.skeleton.num_joints
    T = check_work(duration, controller.hz, J)
    tr = {"t": np.zeros(T), "root_pos": np.zeros((T, 3)), "root_yaw": np.zeros(T),
          "joints": np.zeros((T, J, 3)), "weights": np.zeros((T, 2)),
          "contacts": np.zeros((T, 2), bool)}
    states, clips = [], []
    k_event, inp = 0, Input()
    for k in range(T):
        start = k * dt
        while k_event < len(events) and events[k_event][0] <= start + 1e-9:
            _, inp, q = events[k_event]
            if q is not None:
                controller.queue(q)
            k_event += 1
        controller.step(inp)
        _record(tr, k, controller)
        states.append(controller.state)
        clips.append(">".join(name for name, _, _ in controller.active_clips))
        if progress is not None:
            progress.tick()
    names = controller.skeleton.names
    tr["joint_names"] = np.array(names, dtype=f"<U{max(len(n) for n in names)}")
    tr["state"] = np.array(states, dtype=f"<U{max([len(s) for s in states] + [1])}")
    tr["clips"] = np.array(clips, dtype=f"<U{max([len(c) for c in clips] + [1])}")
    tr["feet"] = np.array(controller.store.feet, np.int64)
    tr["height"] = np.array(controller.store.height)
    return tr


def _record(tr, k, c):
    tr["t"][k] = c.time
    tr["root_pos"][k] = c.root_position
    tr["root_yaw"][k] = c.crowd.s.root_yaw[0]   # continuous (the heading readout wraps)
    tr["joints"][k] = c.pose.positions
    active = c.active_clips
    tr["weights"][k, 0] = active[0][2]
    tr["weights"][k, 1] = active[1][2] if len(active) > 1 else 0.0
    tr["contacts"][k] = c.contacts


def save(trace, path):
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **trace)
