"""The locomotion state machine as data: states, transitions and their settings.

A machine is one JSON document (see `default_machine.json`, which users copy and edit):

  initial      the state a character starts in
  defaults     settings every transition inherits (any transition field below)
  loop         settings for looping a clip that does not loop seamlessly by itself
  steering     max_turn_rate_deg, turn_halflife (s: how fast the heading settles),
               deadzone (|move| below it is no input),
               turn_enter_deg / turn_exit_deg (heading error that starts / ends a turn clip)
  parameters   name -> {"type": "bool" | "float" | "trigger", "default": value}: the game's
               own inputs (Controller.set / trigger), usable in conditions. A trigger is
               true for one step: consumed by the transition it fires, else dropped
  states       name -> {"role": ROLE} or {"clip": NAME} or {"blend_space": BLEND} (a
               direction blend with a "role" too: it plays when the library cannot play
               the blend), and
               "steer": "move" (face the move direction), "facing" (keep Input.facing,
               e.g. strafing) or "clip" (the clip's root turns the heading, its turn scaled
               to the input's angle: a turn on the spot); "loop": false plays the clip once
               (a one-shot), then
               "then": STATE follows at its blend window (absent: the machine's rules,
               whose "*" transitions wait for a one-shot to reach its blend window). BLEND plays a blend space (control/blend_state.py):
               clips        roles or clip names blended (at least two), e.g. walk, run
               params       what drives the weights: ["speed"] or ["speed", "turn_rate"],
                            or ["direction"]: the move direction relative to the held
                            facing picks the two members either side of it (strafing in
                            any direction; what their blend misses is warped, kernels/warp.py)
               halflife     seconds: how fast speed and turn rate follow the input and
                            the steering (a critically damped spring; default 0.2)
               sync         key events synchronised: auto | all | downs (blend/cycles.py)
  layers       a list of {"name", "mask", "mode", "weight"}: poses laid over the base blend
               (kernels/layers.py). mask: body parts (analysis/body_parts.py: upper_body,
               lower_body, spine, head, left_arm, right_arm, left_leg, right_leg) or joint
               names (each with its subtree); mode: override | additive; weight 0..1
               (default 1). Played with `play_layer(name, clip)`.
  lean         {"gain", "max_deg", "halflife"}: the body leans into turns (kernels/lean.py),
               rolling gain * atan(v * omega / 9.81) (the root's ground speed and yaw rate)
               clamped to max_deg, followed on a spring of that halflife (s). Defaults 1.0,
               15, 0.15; absent: no lean (the default machine has it)
  transitions  a list, in priority order, of
               from      a state, a list of states, or "*"
               to        a state
               when      conditions that must all hold: a built-in name (CONDITIONS), a
                         parameter name, "!" before either negates, or a comparison of a
                         parameter with a number ("aim > 0.5"; < <= > >= == !=)
               min_time  seconds the current state must have lasted
               mode      overlap | endpose | inertialize
               duration  seconds of the blend, or "window" for the clips' blend windows
               curve     linear | smooth (the weight ramp)
               sync      none (next clip at its begin, now) | phase (now, next clip at the
                         same gait phase) | foot (at the next foot plant, same phase) |
                         window (when the previous clip reaches its blend_begin, the next
                         starts at its begin: the course's overlap timing)
               halflife  seconds, the decay of inertialization offsets

Each tick the transitions whose `from` matches the current state are tried in order and the
first whose conditions hold wins; if it leads to the current state the character stays.
Transitions into a state the library has no clip for are skipped, so a missing role degrades
to the next rule (no strafe clips: the character turns and walks instead). So are those into
a non-looping state whose clip, once done, could only go on into such states (no walk: no
start_walk, which would end and freeze with the stick held); a blend space
drops the clips the library lacks and is skipped when fewer than two remain.
Validation happens once, on load, and every error names its field.
"""
import math
import os
import pathlib
import re
from dataclasses import dataclass, replace

import numpy as np

from ..errors import LocomotionError
from ..kernels import playback as KP
from ..model import frozen
from ..validation import load_json, number, shown

ROLES = ("idle", "walk", "run", "turn_left", "turn_right", "walk_back", "strafe_left",
         "strafe_right", "diagonal_left", "diagonal_right", "back_diagonal_left",
         "back_diagonal_right", "turn_in_place_left", "turn_in_place_right", "jump",
         "crouch_walk", "start_walk", "start_run", "stop_walk", "stop_run",
         "turn_in_place_left_90", "turn_in_place_right_90", "turn_in_place_left_180",
         "turn_in_place_right_180")
CONDITIONS = ("moving", "run", "facing_locked", "turn_left", "turn_right", "aligned",
              "move_forward", "move_left", "move_right", "move_back", "clip_done",
              "turn_left_90", "turn_right_90", "turn_left_180", "turn_right_180")
MODES = ("overlap", "endpose", "inertialize")
CURVES = ("linear", "smooth")
SYNCS = ("none", "phase", "foot", "window")
STEERS = ("move", "facing", "clip")     # kernels/playback.py STEER_* order
BLEND_PARAMS = ("speed", "turn_rate", "direction")
BLEND_SYNCS = ("auto", "all", "downs")
QUEUE_STATE = "queue"   # the pseudo-state of queued clips (Controller.queue)
RESERVED_NAMES = (QUEUE_STATE, "*")   # no state may take these names
PARAM_TYPES = ("bool", "float", "trigger")
COMPARISONS = ("<", "<=", ">", ">=", "==", "!=")     # kernel op codes: their index
MAX_CONDITION_BITS = 63    # built-ins, parameters and comparisons share one int64 of bits
DEFAULT_PATH = pathlib.Path(__file__).with_name("default_machine.json")
BLEND_PATH = pathlib.Path(__file__).with_name("blend_machine.json")   # walk/run as a blend space
_DEFAULT = {}     # Machine class -> its parsed built-in machine (Machine.default)

_SETTINGS = {"mode": "overlap", "duration": 0.3, "curve": "smooth", "sync": "none",
             "halflife": 0.08}
_STEERING = {"max_turn_rate_deg": 200.0, "turn_halflife": 0.15, "deadzone": 0.1,
             "turn_enter_deg": 35.0, "turn_exit_deg": 12.0}
_TRANSITION_KEYS = ("from", "to", "when", "min_time") + tuple(_SETTINGS)
_STATE_KEYS = ("role", "clip", "blend_space", "steer", "loop", "then")
# a comparison: a parameter name, an operator, a number (nothing else is read: no eval)
_COMPARISON = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|==|!=|<|>)\s*"
                         r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_BLEND_KEYS = ("clips", "params", "halflife", "sync")
LAYER_KEYS = ("name", "mask", "mode", "weight")
LAYER_MODES = ("override", "additive")   # the order of kernels/layers.py MODES
_LEAN = {"gain": 1.0, "max_deg": 15.0, "halflife": 0.15}


@dataclass(frozen=True)
class Transition:
    """One edge: pure data, shared by every character that runs the machine."""
    sources: tuple          # state names, or ("*",)
    target: str
    when: tuple             # ((name, wanted_bool), ...)
    min_time: float = 0.0
    mode: str = "overlap"
    duration: object = 0.3  # seconds, or "window"
    curve: str = "smooth"
    sync: str = "none"
    halflife: float = 0.08
    index: int = -1         # position in the file, for messages (-1: a state's "then")

@dataclass(frozen=True)
class BlendSpec:
    """A state that plays a blend space instead of one clip."""
    clips: tuple                # roles or clip names, in the file's order
    params: tuple = ("speed",)  # blend-space axes driven by the desired speed / turn rate
    halflife: float = 0.2
    sync: str = "auto"


@dataclass(frozen=True)
class State:
    name: str
    role: str = None
    clip: str = None
    steer: str = "move"
    blend: BlendSpec = None
    loop: bool = True       # False: a one-shot
    then: str = None        # a one-shot's next state (None: the machine's rules)


@dataclass(frozen=True)
class Parameter:
    name: str
    type: str               # PARAM_TYPES
    default: float = 0.0


@dataclass(frozen=True)
class Comparison:
    """`parameter op value`, e.g. aim > 0.5; its key (the normalized text) names it in a
    transition's `when`."""
    parameter: str
    op: str
    value: float

    @property
    def key(self):
        return f"{self.parameter} {self.op} {self.value!r}"

    def holds(self, x):
        return {"<": x < self.value, "<=": x <= self.value, ">": x > self.value,
                ">=": x >= self.value, "==": x == self.value, "!=": x != self.value}[self.op]


@dataclass(frozen=True)
class Layer:
    """A pose layer over the base blend: mask names resolved against a skeleton by
    `analysis.body_parts.BodyParts.mask`."""
    name: str
    mask: tuple
    mode: str = "override"
    weight: float = 1.0


@dataclass(frozen=True)
class Lean:
    """Leaning into turns (kernels/lean.py)."""
    gain: float
    max_roll: float         # rad
    halflife: float         # s


@dataclass(frozen=True)
class Steering:
    max_turn_rate: float    # rad/s
    turn_halflife: float    # s
    deadzone: float
    turn_enter: float       # rad
    turn_exit: float        # rad


@dataclass(frozen=True)
class Machine:
    initial: str
    states: dict            # name -> State, in file order
    transitions: tuple
    loop: Transition        # settings for crossfaded loops (sources/target unused)
    steering: Steering
    queue: Transition       # settings for `Controller.queue`: the defaults, course timing
    parameters: dict = None     # name -> Parameter, in file order
    comparisons: dict = None    # key -> Comparison used by the transitions
    play: Transition = None     # settings for `Controller.play`: now, the fade per call
    cancel: Transition = None   # settings for `Controller.cancel`: now, the defaults
    layers: tuple = ()      # Layer, in file order
    lean: Lean = None       # None: upright in turns

    @classmethod
    def load(cls, path=None):
        """Read and validate a machine file (default: the built-in default_machine.json)."""
        if path is not None and not isinstance(path, (str, os.PathLike)):
            raise LocomotionError("machine", f"must be a Machine or a path to a machine file, got "
                                  f"{shown(path)}")
        if not path:
            return cls.default()
        path = pathlib.Path(path)
        return cls.from_dict(load_json(path), where=path.name)

    @classmethod
    def default(cls):
        """The built-in machine, parsed once and shared (a Machine is immutable): each
        Controller on it would otherwise hold its own copy of the parsed file."""
        if cls not in _DEFAULT:
            _DEFAULT[cls] = cls.from_dict(load_json(DEFAULT_PATH), where=DEFAULT_PATH.name)
        return _DEFAULT[cls]

    @classmethod
    def from_dict(cls, data, where="machine"):
        _expect(isinstance(data, dict), where, "must be a JSON object")
        _unknown(data, ("initial", "defaults", "loop", "steering", "parameters", "states",
                        "transitions", "layers", "lean"), where)
        defaults = _settings(data.get("defaults", {}), dict(_SETTINGS), f"{where}:defaults")
        params = _parameters(data.get("parameters", {}), f"{where}:parameters")
        states = _states(data.get("states"), f"{where}:states")
        initial = _state_name(data.get("initial"), states, f"{where}:initial")
        raw = data.get("transitions")
        _expect(isinstance(raw, list), f"{where}:transitions", "must be a list")
        comparisons = {}
        # a one-shot's "then" comes first: it fires when the clip reaches its blend window
        then = tuple(Transition((s.name,), s.then, (("clip_done", True),),
                                **dict(defaults, duration="window", sync="none"))
                     for s in states.values() if s.then is not None)
        transitions = then + tuple(
            _transition(t, i, defaults, states, params, comparisons,
                        f"{where}:transitions[{i}]") for i, t in enumerate(raw))
        bits = len(CONDITIONS) + len(params) + len(comparisons)
        _expect(bits <= MAX_CONDITION_BITS, f"{where}:parameters", f"{bits} conditions in "
                f"all (built-ins, parameters, comparisons): at most {MAX_CONDITION_BITS}")
        loop_settings = _settings(data.get("loop", {}), dict(defaults), f"{where}:loop")
        loop = Transition(("*",), "*", (), **loop_settings)
        queue = Transition(("*",), "queue", (), **dict(defaults, sync="window", duration="window"))
        play = Transition(("*",), "queue", (), **dict(defaults, sync="none", duration="play"))
        cancel = Transition(("*",), "*", (), **dict(defaults, sync="phase"))
        return cls(initial, states, transitions, loop,
                   _steering(data.get("steering", {}), f"{where}:steering"), queue, params,
                   comparisons, play, cancel, layers(data.get("layers", []), f"{where}:layers"),
                   _lean(data["lean"], f"{where}:lean") if "lean" in data else None)

    def with_mode(self, mode):
        """The same machine with every transition and the loop in one mode (the simulate
        CLI's --transition). Endpose keeps loops crossfaded: holding a pose at every seam of
        a loop would stop the limbs once per cycle."""
        _expect(mode in MODES, "transition", f"unknown mode {mode!r} (use {', '.join(MODES)})")
        loop = self.loop if mode == "endpose" else replace(self.loop, mode=mode)
        return replace(self, transitions=tuple(replace(t, mode=mode) for t in self.transitions),
                       loop=loop, queue=replace(self.queue, mode=mode),
                       play=replace(self.play, mode=mode), cancel=replace(self.cancel, mode=mode))

    def condition_bit(self, name):
        """The bit of a condition key (built-in, parameter or comparison) in the kernel's
        condition bits: built-ins first, then parameters, then comparisons."""
        if name in CONDITIONS:
            return CONDITIONS.index(name)
        params = list(self.parameters)
        if name in self.parameters:
            return len(CONDITIONS) + params.index(name)
        return len(CONDITIONS) + len(params) + list(self.comparisons).index(name)

    def parameter_tables(self):
        """(param (P, PT_COLUMNS) float: bit, trigger, default; cmp (Q, CMP_COLUMNS): column,
        op, threshold, bit) for the kernels (P at least 1: an unused column has bit -1)."""
        P = max(len(self.parameters), 1)
        param = np.zeros((P, KP.PT_COLUMNS))
        param[:, KP.PT_BIT] = -1
        for p, x in enumerate(self.parameters.values()):
            param[p] = (self.condition_bit(x.name), x.type == "trigger", x.default)
        cmp = np.zeros((len(self.comparisons), KP.CMP_COLUMNS))
        names = list(self.parameters)
        for q, (key, c) in enumerate(self.comparisons.items()):
            cmp[q] = (names.index(c.parameter), COMPARISONS.index(c.op), c.value,
                      self.condition_bit(key))
        return param, cmp

    @property
    def state_names(self):
        """State ids: the machine's states in file order, then the queue pseudo-state."""
        return tuple(self.states) + (QUEUE_STATE,)

    def compile(self, clip_of):
        """The machine as frozen tables for the playback kernels (kernels/playback.py).
        `clip_of(state name)` gives what plays a state: a clip index, a blend-source code, or
        None when the library cannot play it."""
        names = list(self.states)
        ids = {n: i for i, n in enumerate(names)}
        T = len(self.transitions)
        settings = np.zeros((T + 5, KP.S_COLUMNS))
        tr = np.zeros((T, KP.TR_COLUMNS), np.int64)
        tr_from = np.zeros((T, len(names)), np.uint8)
        tr_min = np.zeros(T)
        seam = replace(self.loop, mode="inertialize")
        for k, t in enumerate(self.transitions + (self.loop, self.queue, seam, self.play,
                                                  self.cancel)):
            settings[k] = _settings_row(t)
        for k, t in enumerate(self.transitions):
            tr[k, KP.TR_TARGET], tr[k, KP.TR_SETTINGS] = ids[t.target], k
            tr[k, KP.TR_WILD] = t.sources == ("*",)
            for name, wanted in t.when:
                tr[k, KP.TR_REQUIRE if wanted else KP.TR_FORBID] |= 1 << self.condition_bit(name)
            tr_from[k] = 1 if t.sources == ("*",) else [n in t.sources for n in names]
            tr_min[k] = t.min_time
        clips = self._without_dead_ends(names, [clip_of(n) for n in names])
        st = self.steering
        steering = np.zeros(KP.STEERING_COLUMNS)
        steering[[KP.ST_DEADZONE, KP.ST_TURN_ENTER, KP.ST_TURN_EXIT, KP.ST_MAX_RATE,
                  KP.ST_HALFLIFE]] = (st.deadzone, st.turn_enter, st.turn_exit,
                                      st.max_turn_rate, st.turn_halflife)
        param, cmp = self.parameter_tables()
        return MachineTables(
            self.state_names, ids[self.initial], frozen(settings), frozen(tr, np.int64),
            frozen(tr_from, np.uint8), frozen(tr_min),
            frozen([KP.EMPTY if c is None else c for c in clips], np.int64),
            frozen([STEERS.index(self.states[n].steer) for n in names], np.int64),
            frozen(steering), frozen(param),
            frozen(cmp.reshape(-1, KP.CMP_COLUMNS)),
            frozen([self.states[n].loop for n in names], np.int64))

    def _without_dead_ends(self, names, clips):
        """clips (what plays each state, None: nothing) with the non-looping states whose
        clip, once done, can only go on into states nothing plays set to None as well: a
        start_walk without a walk would end and freeze there with the stick still held.
        (Repeated: dropping one can leave another with no way on; the initial state stays.)"""
        clips, dropped = list(clips), True
        while dropped:
            dropped = False
            for i, name in enumerate(names):
                if clips[i] is None or self.states[name].loop or name == self.initial:
                    continue
                ons = [t.target for t in self.transitions if ("clip_done", True) in t.when
                       and (t.sources == ("*",) or name in t.sources) and t.target != name]
                if ons and all(clips[names.index(t)] is None for t in ons):
                    clips[i], dropped = None, True
        return clips

    def choose(self, state, conditions, time_in_state, available):
        """The transition the compiled machine takes now from `state` (None: stay), with
        `conditions` {name: value} (built-ins and parameters: bools; a float parameter's
        value also decides its comparisons) and `available(name)` whether the library plays
        a state."""
        tables = self.compile(lambda name: 0 if available(name) else None)
        bits = sum(1 << i for i, c in enumerate(CONDITIONS) if conditions.get(c))
        for name in self.parameters:
            bits |= (1 << self.condition_bit(name)) if conditions.get(name) else 0
        for key, c in self.comparisons.items():
            if c.parameter in conditions and c.holds(float(conditions[c.parameter])):
                bits |= 1 << self.condition_bit(key)
        t = KP.choose.py_func(tables.state_names.index(state), bits, time_in_state, tables.tr,
                              tables.tr_from, tables.tr_min, tables.state_clip,
                              tables.state_loop)
        return None if t < 0 else self.transitions[t]


@dataclass(frozen=True, eq=False)
class MachineTables:
    """A machine compiled for one library (see kernels/playback.py for the layouts)."""
    state_names: tuple     # state ids -> names; the last is the queue pseudo-state
    initial: int
    settings: np.ndarray   # (T + 3, S_COLUMNS): the transitions, then loop, queue and seam
    tr: np.ndarray
    tr_from: np.ndarray
    tr_min: np.ndarray
    state_clip: np.ndarray
    state_steer: np.ndarray
    steering: np.ndarray
    param: np.ndarray      # (P, PT_COLUMNS) the parameters' bits, trigger flags, defaults
    cmp: np.ndarray        # (Q, CMP_COLUMNS) the comparisons
    state_loop: np.ndarray  # (states,) 1 loops, 0 a one-shot

    @property
    def triggers(self):
        """Parameter columns that are triggers (dropped at the end of each step)."""
        return np.flatnonzero(self.param[:, KP.PT_TRIGGER] != 0)

    @property
    def loop_settings(self):
        return self.tr.shape[0]

    @property
    def queue_state(self):
        return len(self.state_names) - 1


def _settings_row(t):
    row = np.zeros(KP.S_COLUMNS)
    row[KP.S_MODE] = MODES.index(t.mode)
    row[KP.S_DURATION] = (KP.WINDOW if t.duration == "window" else KP.PLAY_FADE
                          if t.duration == "play" else float(t.duration))
    row[KP.S_CURVE] = CURVES.index(t.curve)
    row[KP.S_SYNC] = SYNCS.index(t.sync)
    row[KP.S_HALFLIFE] = t.halflife
    return row


# ---------------------------------------------------------------- validation helpers
def _expect(ok, where, what):
    if not ok:
        raise LocomotionError(where, what)


def _unknown(obj, allowed, where):
    for k in obj:
        _expect(k in allowed, f"{where}.{k}", f"unknown field (allowed: {', '.join(allowed)})")


def _number(v, where, low=0.0, strict=False):
    return number(v, where, low, low_open=strict)


def _choice(v, options, where):
    _expect(v in options, where, f"must be one of {', '.join(options)}, got {v!r}")
    return v


def _settings(obj, base, where):
    _expect(isinstance(obj, dict), where, "must be a JSON object")
    _unknown(obj, tuple(_SETTINGS), where)
    out = dict(base)
    for k, v in obj.items():
        f = f"{where}.{k}"
        if k == "duration":
            out[k] = "window" if v == "window" else _number(v, f)
        elif k == "halflife":
            out[k] = _number(v, f, strict=True)
        else:
            out[k] = _choice(v, {"mode": MODES, "curve": CURVES, "sync": SYNCS}[k], f)
    return out


def _states(obj, where):
    _expect(isinstance(obj, dict) and obj, where, "must be a non-empty JSON object")
    states = {}
    for name, s in obj.items():
        f = f"{where}.{name}"
        _expect(name not in RESERVED_NAMES, f, f"{name!r} is reserved (the queue pseudo-state and "
                "the any-state wildcard): rename the state")
        _expect(isinstance(name, str) and name.strip() == name and name, f, "a state name must "
                "be a non-empty string without leading or trailing spaces")
        _expect(isinstance(s, dict), f, "must be a JSON object")
        _unknown(s, _STATE_KEYS, f)
        # a direction blend may name a role too: what plays when the library lacks the blend
        fallback = ("clip" not in s and "role" in s and isinstance(s.get("blend_space"), dict)
                    and s["blend_space"].get("params") == ["direction"])
        _expect(sum(k in s for k in ("role", "clip", "blend_space")) == 1 or fallback, f,
                "needs exactly one of 'role', 'clip' or 'blend_space' (or a direction "
                "'blend_space' with the 'role' to play without it)")
        role = _choice(s["role"], ROLES, f"{f}.role") if "role" in s else None
        clip = s.get("clip")
        _expect(clip is None or (isinstance(clip, str) and clip), f"{f}.clip", "must be a clip name")
        blend = _blend_space(s["blend_space"], f"{f}.blend_space") if "blend_space" in s else None
        steer = _choice(s.get("steer", "move"), STEERS, f"{f}.steer")
        loop = s.get("loop", True)
        _expect(isinstance(loop, bool), f"{f}.loop", f"must be true or false, got {shown(loop)}")
        _expect(loop or blend is None, f"{f}.loop", "a blend space always loops")
        then = s.get("then")
        _expect(then is None or not loop, f"{f}.then", "only a one-shot (\"loop\": false) "
                "has a next state")
        states[name] = State(name, role, clip, steer, blend, loop, then)
    for name, st in states.items():
        if st.then is not None:
            _state_name(st.then, states, f"{where}.{name}.then")
    return states


def _parameters(obj, where):
    _expect(isinstance(obj, dict), where, "must be a JSON object (name -> {\"type\": ...})")
    out = {}
    for name, p in obj.items():
        f = f"{where}.{name}"
        _expect(isinstance(name, str) and _NAME.match(name) is not None, f,
                "a parameter name must be letters, digits and _ (not starting with a digit)")
        _expect(name not in CONDITIONS, f, f"{name!r} shadows the built-in condition of that "
                "name: rename the parameter")
        _expect(isinstance(p, dict), f, "must be a JSON object with a \"type\"")
        _unknown(p, ("type", "default"), f)
        kind = _choice(p.get("type"), PARAM_TYPES, f"{f}.type")
        d = p.get("default", False if kind != "float" else 0.0)
        if kind == "float":
            d = _number(d, f"{f}.default", low=None)
        else:
            _expect(isinstance(d, bool), f"{f}.default", f"must be true or false, got {shown(d)}")
            _expect(kind == "bool" or not d, f"{f}.default", "a trigger starts unset")
        out[name] = Parameter(name, kind, float(d))
    return out


def condition(text, params, comparisons, where):
    """(key, wanted) of one `when` entry: a built-in or parameter name, "!" negating, or a
    comparison "name op number" (registered in `comparisons`). Parsed, never evaluated."""
    _expect(isinstance(text, str), where, f"must be a condition (a string), got {shown(text)}")
    m = _COMPARISON.match(text)
    if m:
        name, op, value = m.group(1), m.group(2), float(m.group(3))
        _expect(name in params, where, f"unknown parameter {name!r} in {text!r} (parameters: "
                f"{', '.join(params) or 'none declared'})")
        _expect(params[name].type != "trigger", where, f"{name!r} is a trigger: use it as a "
                "name, not in a comparison")
        c = Comparison(name, op, value)
        comparisons.setdefault(c.key, c)
        return c.key, True
    name = text[1:] if text.startswith("!") else text
    if name in CONDITIONS or name in params:
        return name, not text.startswith("!")
    if _NAME.match(name) is None:
        raise LocomotionError(where, f"cannot read condition {text!r}: a name, '!name' or "
                              f"'name op number' (op: {' '.join(COMPARISONS)})")
    raise LocomotionError(where, f"unknown condition or parameter {name!r} (built-ins: "
                          f"{', '.join(CONDITIONS)}; parameters: "
                          f"{', '.join(params) or 'none declared'}; '!' negates)")


def _state_name(v, states, where):
    """v if it names one of `states` (checked to be a string first: a list is no name)."""
    _expect(isinstance(v, str), where, f"must be a state name (a string), got {shown(v)}")
    _expect(v in states, where, f"{v!r} is not a state (states: {', '.join(states)})")
    return v


def _names(v, options, where, what, least):
    """A list of at least `least` distinct strings (from `options` when given)."""
    _expect(isinstance(v, list) and len(v) >= least, where,
            f"must be a list of at least {least} {what}, got {v!r}")
    for i, x in enumerate(v):
        f = f"{where}[{i}]"
        if options:
            _choice(x, options, f)
        _expect(isinstance(x, str) and x, f, f"must be a non-empty string, got {x!r}")
        _expect(x not in v[:i], f, f"{x!r} is listed twice")
    return tuple(v)


def _blend_space(obj, where):
    _expect(isinstance(obj, dict), where, "must be a JSON object")
    _unknown(obj, _BLEND_KEYS, where)
    _expect("clips" in obj, f"{where}.clips", "missing (the roles or clip names to blend)")
    clips = _names(obj["clips"], None, f"{where}.clips", "roles or clip names", 2)
    params = _names(obj.get("params", ["speed"]), BLEND_PARAMS, f"{where}.params",
                    "blend-space params", 1)
    _expect("direction" not in params or len(params) == 1, f"{where}.params",
            "\"direction\" is a blend space of its own: no other param with it")
    halflife = _number(obj.get("halflife", 0.2), f"{where}.halflife", strict=True)
    sync = _choice(obj.get("sync", "auto"), BLEND_SYNCS, f"{where}.sync")
    return BlendSpec(clips, params, halflife, sync)


def _transition(obj, index, defaults, states, params, comparisons, where):
    _expect(isinstance(obj, dict), where, "must be a JSON object")
    _unknown(obj, _TRANSITION_KEYS, where)
    src = obj.get("from")
    sources = (src,) if isinstance(src, str) else tuple(src) if isinstance(src, list) else None
    _expect(bool(sources), f"{where}.from", "must be a state, a list of states or '*'")
    for i, s in enumerate(sources):
        f = f"{where}.from" + (f"[{i}]" if isinstance(src, list) else "")
        if not (s == "*" and len(sources) == 1):
            _state_name(s, states, f)
    target = _state_name(obj.get("to"), states, f"{where}.to")
    when = obj.get("when", [])
    _expect(isinstance(when, list), f"{where}.when", "must be a list of condition names")
    conds = [condition(c, params, comparisons, f"{where}.when[{i}]") for i, c in enumerate(when)]
    min_time = _number(obj.get("min_time", 0.0), f"{where}.min_time")
    settings = _settings({k: v for k, v in obj.items() if k in _SETTINGS}, defaults, where)
    return Transition(sources, target, tuple(conds), min_time, index=index, **settings)


def _steering(obj, where):
    _expect(isinstance(obj, dict), where, "must be a JSON object")
    _unknown(obj, tuple(_STEERING), where)
    v = dict(_STEERING)
    for k in obj:
        v[k] = _number(obj[k], f"{where}.{k}", strict=k in ("max_turn_rate_deg", "turn_halflife"))
    _expect(v["turn_exit_deg"] <= v["turn_enter_deg"], f"{where}.turn_exit_deg",
            "must not exceed turn_enter_deg")
    _expect(v["deadzone"] < 1.0, f"{where}.deadzone", "must be below 1")
    return Steering(math.radians(v["max_turn_rate_deg"]), v["turn_halflife"], v["deadzone"],
                    math.radians(v["turn_enter_deg"]), math.radians(v["turn_exit_deg"]))


def _lean(obj, where):
    _expect(isinstance(obj, dict), where, "must be a JSON object")
    _unknown(obj, tuple(_LEAN), where)
    v = dict(_LEAN, **obj)
    gain = _number(v["gain"], f"{where}.gain")
    max_deg = number(v["max_deg"], f"{where}.max_deg", 0.0, 60.0, what="an angle in degrees")
    halflife = _number(v["halflife"], f"{where}.halflife", strict=True)
    return Lean(gain, math.radians(max_deg), halflife)


def layers(obj, where):
    """The machine's "layers" list as Layers (names unique; masks checked to be lists of
    names here, against the skeleton when a crowd is built)."""
    _expect(isinstance(obj, list), where, "must be a list of layers")
    out = []
    for i, x in enumerate(obj):
        f = f"{where}[{i}]"
        _expect(isinstance(x, dict), f, "must be a JSON object")
        _unknown(x, LAYER_KEYS, f)
        name = x.get("name")
        _expect(isinstance(name, str) and name and name.strip() == name, f"{f}.name",
                f"must be a non-empty name, got {shown(name)}")
        _expect(name not in [l.name for l in out], f"{f}.name", f"{name!r} is listed twice")
        _expect("mask" in x, f"{f}.mask", "missing (body parts or joint names)")
        mask = _names(x["mask"], None, f"{f}.mask", "body parts or joint names", 1)
        mode = _choice(x.get("mode", "override"), LAYER_MODES, f"{f}.mode")
        weight = number(x.get("weight", 1.0), f"{f}.weight", 0.0, 1.0, what="a weight")
        out.append(Layer(name, mask, mode, weight))
    return tuple(out)
