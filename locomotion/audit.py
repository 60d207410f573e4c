"""Transition-quality audit (`library DIR --audit`): every transition of the state machine
between the states the library can play, run on scripted input from several phases of the
source state, measured, and ranked worst first.

For each pair (from A, to B) and each phase: from a standstill the input that leads to A
(walk forward first for the turns; walk or run, then let go, for the stops) is held until A
has played SETTLE_S (TURN_SETTLE_S for a turn) plus the phase's share of A's cycle (a start
or stop: the phase's share of its clip); then the input switches to B's, given in the
character's own frame at that moment (forward, 90 degrees left or right, back; strafes and
walking back keep the facing), and HORIZON_S more are played. Measured, from the step the
state becomes B (the window: WINDOW_S from two steps before it):
- peak_accel_ratio: the largest joint acceleration in the window over the largest in A's
  and B's clips as their states play them (their cycles, sampled at the same rate): above
  ~1.5 a person sees a jerk;
- skate_cm_s: how fast the feet slide in the window while the controller says they are
  planted (`analysis.skate.contact_speed`, horizontal, the slower of heel and toe), cm/s;
- heading_settle_s: from the input's switch until the heading is within HEADING_TOL of the
  input (of the kept facing for strafes), HORIZON_S if never;
- speed_settle_s: from the input's switch until the root's speed is within SPEED_TOL of B's
  clip speed (SPEED_FLOOR m/s for a stop; a start's is the gait it leads to), HORIZON_S if
  never.
Each measure is the worst over the phases. `badness` is the largest measure as a share of
its limit (LIMITS): a pair at 1 or more is flagged in `warnings`.
"""
import math

import numpy as np

from .analysis.skate import contact_speed
from .control.blend_state import MAX_DIRECTION_GAP, widest_gap
from .control.controller import Controller, Input
from .control.store import ClipStore
from .errors import LocomotionError
from .kernels.fk import fk_into
from .kernels.sample import sample_into

HZ = 60
PHASES = (0.0, 1 / 3, 2 / 3)
SETTLE_S = 1.2
TURN_SETTLE_S = 0.1
REACH_S = 3.0          # the source state must be reached within this
HORIZON_S = 2.0
WINDOW_S = 0.5
HEADING_TOL = math.radians(15.0)
SPEED_TOL = 0.1
SPEED_FLOOR = 0.05     # m/s: "stopped"
SPEED_SMOOTH_S = 0.1
LIMITS = {"peak_accel_ratio": 1.5, "skate_cm_s": 15.0, "heading_settle_s": 1.5,
          "speed_settle_s": 1.5}
MEASURES = tuple(LIMITS)
UNREACHABLE = "unreachable"   # measure_pair: the scripted input never gets to the source


def _dirs(heading):
    f = np.array([math.sin(heading), math.cos(heading)])
    left = np.array([math.cos(heading), -math.sin(heading)])
    return f, left


def state_input(state, heading):
    """(Input, target heading or None) that leads to a state, in the frame of `heading`."""
    f, left = _dirs(heading)
    role = _role(state)
    table = {"idle": ((0.0, 0.0), False, None), "walk": (f, False, None),
             "run": (f, True, None), "start_walk": (f, False, None),
             "start_run": (f, True, None), "stop_walk": ((0.0, 0.0), False, None),
             "stop_run": ((0.0, 0.0), False, None), "turn_left": (left, False, None),
             "turn_right": (-left, False, None), "walk_back": (-f, False, heading),
             "strafe_left": (left, False, heading), "strafe_right": (-left, False, heading),
             "strafe_forward": (f, False, heading)}
    if role not in table:
        return None
    move, run, facing = table[role]
    inp = Input(tuple(float(v) for v in move), run, facing)
    if facing is not None:
        return inp, facing
    if role in ("idle", "stop_walk", "stop_run"):
        return inp, heading
    return inp, math.atan2(move[0], move[1])


# a stop is reached from the gait it ends; a one-shot's speed target is where it leads
STOPPED_FROM = {"stop_walk": "walk", "stop_run": "run"}
LEADS_TO = {"start_walk": "walk", "start_run": "run", "stop_walk": "idle", "stop_run": "idle"}


def _role(state):
    """The role a state stands for: its own, "walk" for a blend space (forward input plays
    it; "strafe_forward" for a direction blend: with the facing held), else its name."""
    if state.role:
        return state.role
    if state.blend is not None:
        return "strafe_forward" if _direction_blend(state) else "walk"
    return state.name


def _direction_blend(state):
    return state.blend is not None and state.blend.params == ("direction",)


def _clips_of(library, state):
    """Names of the library clips a state plays (a blend space: its members; a direction
    blend only with a member every MAX_DIRECTION_GAP around the circle, else its role)."""
    names = state.blend.clips if state.blend is not None else (state.role or state.clip,)
    if _direction_blend(state) and not _covers_the_circle(library, names):
        names = (state.role,) if state.role else ()
    out = []
    for n in names:
        name = library.roles.get(n, n)
        if name in library.clips:
            out.append(name)
    return out


def _covers_the_circle(library, names):
    store = ClipStore.of(library)
    ks = [store.index[library.roles.get(n, n)] for n in names
          if library.roles.get(n, n) in store.index]
    return len(ks) >= 2 and widest_gap(
        np.array([store.infos[k].direction for k in ks])) <= MAX_DIRECTION_GAP


def _clip_peak(lc, hz):
    """The largest joint acceleration of a clip as its state plays it: over its cycle (the
    whole clip without one), sampled at hz with its own interpolation."""
    clip = lc.clip
    b, e = lc.ann.cycle[:2]
    b, e = (max(0.0, b), min(e, clip.duration)) if e - b > 2.0 / hz else (0.0, clip.duration)
    n = int((e - b) * hz) + 1
    if n < 3:
        return 0.0
    J = clip.skeleton.num_joints
    rot, pos = np.zeros((n, J, 4)), np.zeros((n, J, 3))
    sample_into(rot, pos, clip.rotations, clip.translations, b + np.arange(n) / hz,
                clip.frame_time, False)
    world_rot, world_pos = np.zeros_like(rot), np.zeros_like(pos)
    fk_into(world_rot, world_pos, rot, pos, clip.skeleton.parents)
    return float(_accel(world_pos, 1.0 / hz).max())


def _accel(pos, dt):
    second = pos[2:] - 2 * pos[1:-1] + pos[:-2]
    return np.linalg.norm(second, axis=-1).max(axis=1) / dt ** 2


class _Run:
    """One controller stepped by hand, recording what the measures need."""

    def __init__(self, library, machine):
        self.ctrl = Controller(library, hz=HZ, machine=machine)
        self.joints, self.root, self.yaw, self.states, self.contacts = [], [], [], [], []

    def step(self, inp):
        c = self.ctrl
        c.step(inp)
        self.joints.append(c.pose.positions)
        self.root.append(c.root_position)
        self.yaw.append(c.crowd.s.root_yaw[0])   # continuous, as a trace's root_yaw
        self.states.append(c.state)
        self.contacts.append(c.contacts)

    def hold(self, inp, seconds, until=None):
        for _ in range(int(round(seconds * HZ))):
            self.step(inp)
            if until is not None and until():
                return True
        return until is None


def _reach(run, machine, source):
    """Drive the controller into `source`; False when it never gets there."""
    st = machine.states[source]
    if st.role in ("turn_left", "turn_right"):
        walk = state_input(machine.states["walk"] if "walk" in machine.states else st, 0.0)[0]
        run.hold(walk, 1.0)
        if "walk" in machine.states and run.ctrl.state != "walk":   # a start still playing
            run.hold(walk, REACH_S, until=lambda: run.ctrl.state == "walk")
    gait = STOPPED_FROM.get(_role(st))
    if gait is not None:       # walk (run) first, then let go
        lead = next((n for n, s in machine.states.items() if _role(s) == gait), None)
        if lead is None or not _reach(run, machine, lead):
            return False
        run.hold(state_input(machine.states[lead], run.ctrl.heading)[0], SETTLE_S)
    inp = state_input(st, run.ctrl.heading)
    if inp is None:
        return False
    if not run.hold(inp[0], REACH_S, until=lambda: run.ctrl.state == source):
        return False
    return True


def _cycle_s(library, state):
    names = _clips_of(library, state)
    if not names:
        return 1.0
    lc = library.clips[names[0]]
    b, e = lc.ann.cycle[:2]
    return max(e - b, lc.clip.frame_time)


def _first(mask):
    k = np.flatnonzero(mask)
    return None if len(k) == 0 else int(k[0])


def measure_pair(library, machine, source, target, phase, ctx):
    """The four measures of one switch source -> target from one phase; None when the
    machine does not take it on this input, UNREACHABLE when it never gets to the source."""
    run = _Run(library, machine)
    if not _reach(run, machine, source):
        return UNREACHABLE
    st_a, st_b = machine.states[source], machine.states[target]
    if _role(st_a) in LEADS_TO:    # a start or stop: from a phase of the clip, not a cycle
        names = _clips_of(library, st_a)
        # two steps at least: the measures look two steps back from the input's switch
        hold = max(phase * library.clips[names[0]].clip.duration, 2.0 / HZ)
    else:
        hold = (TURN_SETTLE_S if _role(st_a).startswith("turn") else SETTLE_S) \
            + phase * _cycle_s(library, st_a)
    run.hold(state_input(st_a, run.ctrl.heading)[0] if st_a.steer == "move" or
             st_a.role == "idle" else state_input(st_a, run.yaw[-1])[0], hold)
    if run.ctrl.state != source:
        return None
    got = state_input(st_b, run.ctrl.heading)
    if got is None:
        return None
    inp, want_yaw = got
    k0 = len(run.states)
    run.hold(inp, HORIZON_S)
    st_now = machine.states.get(run.ctrl.state)
    if target not in run.states[k0:] and st_now is not None and not st_now.loop:
        # on the way through a one-shot (a stop): the target follows once it is done
        run.hold(inp, HORIZON_S, until=lambda: run.ctrl.state == target)
    states = np.array(run.states[k0:])
    k_switch = _first(states == target)
    if k_switch is None:
        return None
    joints, root, yaw, contacts = (np.array(x[k0 - 2:]) for x in
                                   (run.joints, run.root, run.yaw, run.contacts))
    ks = k_switch + 2
    window = slice(max(ks - 2, 0), min(ks + int(WINDOW_S * HZ), len(joints)))
    peak = float(_accel(joints[window], 1.0 / HZ).max()) if window.stop - window.start > 2 \
        else 0.0
    names = _clips_of(library, st_a) + _clips_of(library, st_b)
    src_peak = max([ctx["peaks"][n] for n in names] + [1e-9])
    skate = contact_speed(joints[window], 1.0 / HZ, ctx["feet"], contacts[window],
                          horizontal=True)
    after = slice(2, None)
    err = np.abs(np.remainder(yaw[after] - want_yaw + np.pi, 2 * np.pi) - np.pi)
    k_head = _first(err <= HEADING_TOL)
    speed = _speed(root)[after]
    role_b = LEADS_TO.get(_role(st_b), _role(st_b))
    lc_b = library.by_role("walk" if role_b == "strafe_forward" else role_b)
    target_speed = 0.0 if (role_b == "idle" or lc_b is None) else lc_b.ann.speed
    tol = max(SPEED_TOL * target_speed, SPEED_FLOOR)
    k_speed = _first(np.abs(speed - target_speed) <= tol)
    return {"peak_accel_ratio": peak / src_peak,
            "skate_cm_s": 100.0 * (skate.mean if np.isfinite(skate.mean) else 0.0),
            "heading_settle_s": HORIZON_S if k_head is None else k_head / HZ,
            "speed_settle_s": HORIZON_S if k_speed is None else k_speed / HZ}


def _speed(root):
    v = np.zeros(len(root))
    k = max(1, int(round(SPEED_SMOOTH_S * HZ / 2)))
    if len(root) > 2 * k:
        d = root[2 * k:, [0, 2]] - root[:-2 * k, [0, 2]]
        v[k:-k] = np.hypot(d[:, 0], d[:, 1]) * HZ / (2 * k)
        v[:k], v[-k:] = v[k], v[-k - 1]
    return v


def machine_pairs(machine, library):
    """(source, target) state pairs of the machine's transitions whose both ends the library
    can play and the scripted input can lead to (`state_input`: a state entered through the
    machine's parameters, such as the crouch walk or the jump, is left out), in the
    machine's order."""
    playable = [n for n, s in machine.states.items() if _clips_of(library, s)
                and state_input(s, 0.0) is not None]
    pairs = []
    for tr in machine.transitions:
        sources = playable if "*" in tr.sources else [s for s in tr.sources if s in playable]
        for s in sources:
            if s != tr.target and tr.target in playable and (s, tr.target) not in pairs:
                pairs.append((s, tr.target))
    return pairs


def audit(library, machine=None, phases=PHASES):
    """{"pairs": [...worst first], "warnings": [...]} for a ClipLibrary."""
    from .control.machine import Machine
    machine = machine if isinstance(machine, Machine) else Machine.load(machine)
    ref = library.by_role("walk") or next(iter(library.clips.values()))
    ctx = {"peaks": {n: _clip_peak(c, HZ) for n, c in library.clips.items()},
           "feet": ((ref.ann.feet["left"]), (ref.ann.feet["right"]))}
    pairs, warnings, unreachable = [], list(library.warnings), set()
    for source, target in machine_pairs(machine, library):
        results = []
        for p in phases if source not in unreachable else ():
            r = measure_pair(library, machine, source, target, p, ctx)
            if r == UNREACHABLE:
                unreachable.add(source)
                break
            if r is not None:
                results.append(r)
        if not results:
            warnings.append({"clip": None, "code": "transition_not_taken",
                             "message": f"{source} -> {target}: never taken on the scripted "
                                        "input (an earlier transition wins, or the source "
                                        "state is never reached)"})
            continue
        row = {"from": source, "to": target, "phases": len(results)}
        for m in MEASURES:
            row[m] = float(max(r[m] for r in results))
        row["badness"] = max(row[m] / LIMITS[m] for m in MEASURES)
        pairs.append(row)
    pairs.sort(key=lambda r: (-r["badness"], r["from"], r["to"]))
    for r in pairs:
        if r["badness"] >= 1.0:
            worst = max(MEASURES, key=lambda m: r[m] / LIMITS[m])
            warnings.append({"clip": None, "code": "bad_transition",
                             "message": f"{r['from']} -> {r['to']}: {worst} {r[worst]:.2f} "
                                        f"(limit {LIMITS[worst]:g})"})
    return {"pairs": pairs, "warnings": warnings, "limits": dict(LIMITS)}


def print_table(result):
    print(f"{'from':14s} {'to':14s} {'accel x':>8s} {'skate':>7s} {'heading':>8s} "
          f"{'speed':>7s}  (worst first; limits {', '.join(f'{k} {v:g}' for k, v in LIMITS.items())})")
    for r in result["pairs"]:
        flag = "  <-- bad" if r["badness"] >= 1.0 else ""
        print(f"{r['from']:14s} {r['to']:14s} {r['peak_accel_ratio']:8.2f} "
              f"{r['skate_cm_s']:7.1f} {r['heading_settle_s']:8.2f} {r['speed_settle_s']:7.2f}"
              + flag)
    for w in result["warnings"]:
        print(f"warning: {w['clip'] or '-'}: {w['code']}: {w['message']}")


def plot(result, path):
    """Heat maps (from x to) of each measure as a share of its limit, into a PNG."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise LocomotionError("--plot", "needs matplotlib (pip install matplotlib)") from None
    from .fileio import atomic_path
    states = sorted({r["from"] for r in result["pairs"]} | {r["to"] for r in result["pairs"]})
    idx = {s: i for i, s in enumerate(states)}
    fig, axes = plt.subplots(2, 2, figsize=(11, 9.5), constrained_layout=True)
    for ax, m in zip(axes.flat, MEASURES):
        grid = np.full((len(states), len(states)), np.nan)
        for r in result["pairs"]:
            grid[idx[r["from"]], idx[r["to"]]] = r[m]
        im = ax.imshow(grid / LIMITS[m], cmap="RdYlGn_r", vmin=0.0, vmax=2.0)
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.2f}" if v < 10 else f"{v:.0f}", ha="center",
                        va="center", fontsize=8)
        ax.set_xticks(range(len(states)), states, rotation=45, ha="right", fontsize=8)
        ax.set_yticks(range(len(states)), states, fontsize=8)
        ax.set_title(f"{m} (limit {LIMITS[m]:g})", fontsize=10)
        ax.set_xlabel("to", fontsize=9)
        ax.set_ylabel("from", fontsize=9)
    fig.colorbar(im, ax=list(axes.flat), shrink=0.6, label="share of the limit (red: bad)")
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
