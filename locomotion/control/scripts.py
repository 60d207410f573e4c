"""Deterministic input scripts for `simulate` (its JSON format as a dict), from a seed.

- `transition_stress_script`: a transition forced every 1-2 s between walk, run, turns
  (walking, the move direction swung 60-120 deg left or right) and stop; never the same
  action twice in a row, never "walk" straight after a turn (that only ends the turn), and a
  turn only while moving (from standing it would only start walking).
- `random_soak_script`: random input every 0.2-3 s: direction, magnitude (a fifth of the
  events stop), run; optionally a facing to hold (strafe / walk back).

A numpy Generator (PCG64) seeded with `seed` makes every draw; times and values are rounded
(ms, 1e-4) so the JSON is short and reads back to the same floats: the same (duration, seed)
gives the same script, bit for bit, on every run.
"""
import math

import numpy as np

from ..errors import LocomotionError
from ..validation import number

ACTIONS = ("walk", "run", "turn_left", "turn_right", "stop")
NEXT = {   # what may follow each action so that every event changes the controller's state
    "walk": ("run", "turn_left", "turn_right", "stop"),
    "run": ("walk", "turn_left", "turn_right", "stop"),
    "turn_left": ("run", "turn_right", "stop"),
    "turn_right": ("run", "turn_left", "stop"),
    "stop": ("walk", "run"),   # a "turn" from standing would only start walking
}
STRESS_GAP_S = (1.0, 2.0)
TURN_DEG = (60.0, 120.0)
SOAK_GAP_S = (0.2, 3.0)
SOAK_STOP_SHARE = 0.2
SOAK_FACING_SHARE = 0.25


def _move(heading, magnitude=1.0):
    """[x, z] asking for `heading` (yaw: atan2(x, z))."""
    return [round(magnitude * math.sin(heading), 4), round(magnitude * math.cos(heading), 4)]


def _check(duration):
    return number(duration, "duration", 0.0, low_open=True, what="a number of seconds")


def _times(rng, duration, gap):
    """Event times from 0 with gaps drawn in [gap[0], gap[1]] s, all before `duration`."""
    times, t = [], 0.0
    while t < duration:
        times.append(t)
        t = round(t + rng.uniform(*gap), 3)
    return times


def _stress(duration, seed):
    duration = _check(duration)
    rng = np.random.default_rng(seed)
    heading, action, events, actions = 0.0, "walk", [], []
    for t in _times(rng, duration, STRESS_GAP_S):
        if events:
            options = NEXT[action]
            action = options[int(rng.integers(len(options)))]
        if action.startswith("turn"):
            swing = math.radians(rng.uniform(*TURN_DEG))
            heading += swing if action == "turn_left" else -swing   # positive yaw turns left
        move = [0.0, 0.0] if action == "stop" else _move(heading)
        events.append({"t": t, "move": move, "run": action == "run"})
        actions.append(action)
    return {"duration": duration, "events": events}, actions


def transition_stress_script(duration, seed=0):
    """{"duration", "events"}: starts walking along +Z at t = 0, then forces a transition
    every 1-2 s (see the module doc)."""
    return _stress(duration, seed)[0]


def transition_stress_actions(duration, seed=0):
    """The action of each event of `transition_stress_script(duration, seed)`, in order:
    walk, run, turn_left, turn_right or stop."""
    return _stress(duration, seed)[1]


def random_soak_script(duration, seed=0, facing=False):
    """{"duration", "events"}: a new random input every 0.2-3 s. facing=True makes about a
    quarter of the moving events hold a random facing yaw (strafe / walk back)."""
    duration = _check(duration)
    rng = np.random.default_rng(seed)
    events = []
    for t in _times(rng, duration, SOAK_GAP_S):
        heading = rng.uniform(-math.pi, math.pi)
        magnitude = rng.uniform(0.3, 1.0)
        stop = rng.random() < SOAK_STOP_SHARE
        run = bool(rng.random() < 0.5)
        hold = rng.random() < SOAK_FACING_SHARE
        yaw = round(rng.uniform(-math.pi, math.pi), 4)
        e = {"t": t, "move": [0.0, 0.0] if stop else _move(heading, magnitude), "run": run}
        if facing and hold and not stop:
            e["facing"] = yaw
        events.append(e)
    return {"duration": duration, "events": events}


def main(argv=None):
    """`python -m locomotion.control.scripts stress|soak --duration S [--seed N] [--facing]
    --out SCRIPT.json`: write a script for `python -m locomotion simulate --script`."""
    import argparse
    import json
    import sys

    from ..fileio import atomic_write_text
    p = argparse.ArgumentParser(prog="python -m locomotion.control.scripts")
    p.add_argument("kind", choices=("stress", "soak"))
    p.add_argument("--duration", type=float, required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--facing", action="store_true", help="soak: hold facings too")
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    try:
        script = transition_stress_script(args.duration, args.seed) if args.kind == "stress" \
            else random_soak_script(args.duration, args.seed, args.facing)
        atomic_write_text(args.out, json.dumps(script) + "\n")
    except (LocomotionError, OSError) as e:
        where, what = (e.where, e.what) if isinstance(e, LocomotionError) else (args.out, e)
        print(f"error: {where}: {what}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}: {len(script['events'])} events over {args.duration:g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
