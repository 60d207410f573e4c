"""Arguments bound once: the arrays a high-arity kernel takes every step, held in one numba
structref that the step passes instead (a Controller's step is mostly call overhead: numba
checks and unboxes each array argument, ~0.1-0.3 us apiece, and decide_switch_into takes 59).

    b = bind_decide(go, go_late, ..., play_fade)     # once, when the crowd is made
    switched, playing = decide_switch_bound(b)       # each step: one argument to unbox

A bound struct holds the arrays themselves (views of the crowd's buffers, written in place),
so it stays valid as long as no array is re-homed (replaced by another object); the crowd
binds after its layout has re-homed them. The adapters only unpack the struct and call the
kernel, which stays a pure function of its arrays: the same bits.
"""
from numba import njit, types
from numba.core.extending import overload
from numba.experimental import structref

from .playback import decide_switch_into
from .sources import direction_step_into, playing_into, posed_into


@structref.register
class BoundType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(t)) for name, t in fields)


class Bound(structref.StructRefProxy):
    """A bound struct on the Python side: only passed back to its adapter."""


structref.define_boxing(BoundType, Bound)


def bundler(fields):
    """A jitted constructor of a struct with these field names from as many values."""
    def bundle(*args):
        raise NotImplementedError("called from jitted code only")

    @overload(bundle)
    def _bundle(*args):
        typ = BoundType(list(zip(fields, args)))
        body = "\n".join(f"    st.{f} = args[{k}]" for k, f in enumerate(fields))
        scope = {"new": structref.new, "typ": typ}
        exec(f"def impl(*args):\n    st = new(typ)\n{body}\n    return st", scope)
        return scope["impl"]
    return bundle


_DECIDE = bundler((
    "go", "go_late", "go_entry", "prep", "state", "time_in_state", "resume", "pend",
    "pend_armed", "queue", "queue_head", "queue_len", "conds_out", "heading_step_out",
    "heading_rate", "fade", "slot_clip", "slot_time", "slot_loop", "weight", "last_times",
    "root_yaw", "move", "run", "facing", "ct", "downs", "st", "tr", "tr_from", "tr_min",
    "state_clip", "state_steer", "steering", "src_f", "src_w", "src_seg", "src_period",
    "params", "param", "cmp", "state_loop", "latch", "cut", "cancel", "contacts",
    "last_delta", "clip_turn", "turn_scale", "dt", "triggers", "rec", "enter_src", "changed",
    "prev_state", "fade_curve", "slot_rate", "loop_set", "play_fade", "play_rows", "play_held",
    "go_rows", "go_first", "play_counts"))


@njit(cache=True)
def bind_decide(go, go_late, go_entry, prep, state, time_in_state, resume, pend, pend_armed,
                queue, queue_head, queue_len, conds_out, heading_step_out, heading_rate, fade,
                slot_clip, slot_time, slot_loop, weight, last_times, root_yaw, move, run,
                facing, ct, downs, st, tr, tr_from, tr_min, state_clip, state_steer, steering,
                src_f, src_w, src_seg, src_period, params, param, cmp, state_loop, latch, cut,
                cancel, contacts, last_delta, clip_turn, turn_scale, dt, triggers, rec,
                enter_src, changed, prev_state, fade_curve, slot_rate, loop_set, play_fade,
                play_rows, play_held, go_rows, go_first, play_counts):
    """decide_switch_into's arguments (in its order), then playing_into's outputs, bound for
    `decide_switch_bound`."""
    return _DECIDE(go, go_late, go_entry, prep, state, time_in_state, resume, pend, pend_armed,
                   queue, queue_head, queue_len, conds_out, heading_step_out, heading_rate, fade,
                   slot_clip, slot_time, slot_loop, weight, last_times, root_yaw, move, run,
                   facing, ct, downs, st, tr, tr_from, tr_min, state_clip, state_steer,
                   steering, src_f, src_w, src_seg, src_period, params, param, cmp, state_loop,
                   latch, cut, cancel, contacts, last_delta, clip_turn, turn_scale, dt,
                   triggers, rec, enter_src, changed, prev_state, fade_curve, slot_rate,
                   loop_set, play_fade, play_rows, play_held, go_rows, go_first, play_counts)


@njit(cache=True)
def decide_switch_bound(b):
    """decide_switch_into on bound arguments (`bind_decide`): (how many switch, or -1: some
    character prepares a blend source first; then how many play some source, by
    sources.playing_into once the switches are made, else 0: the crowd finds them later)."""
    switched = decide_switch_into(
        b.go, b.go_late, b.go_entry, b.prep, b.state, b.time_in_state, b.resume, b.pend,
        b.pend_armed, b.queue, b.queue_head, b.queue_len, b.conds_out, b.heading_step_out,
        b.heading_rate, b.fade, b.slot_clip, b.slot_time, b.slot_loop, b.weight, b.last_times,
        b.root_yaw, b.move, b.run, b.facing, b.ct, b.downs, b.st, b.tr, b.tr_from, b.tr_min,
        b.state_clip, b.state_steer, b.steering, b.src_f, b.src_w, b.src_seg, b.src_period,
        b.params, b.param, b.cmp, b.state_loop, b.latch, b.cut, b.cancel, b.contacts,
        b.last_delta, b.clip_turn, b.turn_scale, b.dt, b.triggers, b.rec, b.enter_src,
        b.changed, b.prev_state, b.fade_curve, b.slot_rate, b.loop_set, b.play_fade)
    playing = 0
    if switched >= 0 and b.play_counts.shape[0]:
        playing = playing_into(b.play_rows, b.play_held, b.go_rows, b.go_first, b.play_counts,
                               b.slot_clip, b.slot_rate)
    return switched, playing


_DIRECTION_STEP = bundler((
    "direction", "w", "spring", "spring_rate", "halflife", "around", "around_dir", "phase",
    "times", "prev_times", "wrap", "root_pos", "root_yaw", "knot_u", "knot_t", "synced",
    "span_begin", "span_end", "traj", "first", "count", "t0", "frame_time", "step", "rows",
    "held", "move", "facing", "heading", "deadzone", "slot_time", "delta", "slot_clip",
    "weight_mid", "dt"))


@njit(cache=True)
def bind_direction_step(direction, w, spring, spring_rate, halflife, around, around_dir, phase,
                        times, prev_times, wrap, root_pos, root_yaw, knot_u, knot_t, synced,
                        span_begin, span_end, traj, first, count, t0, frame_time, step, rows,
                        held, move, facing, heading, deadzone, slot_time, delta, slot_clip,
                        weight_mid, dt):
    """direction_step_into's arguments but step_dt, bound for `direction_step_bound`."""
    return _DIRECTION_STEP(direction, w, spring, spring_rate, halflife, around, around_dir,
                           phase, times, prev_times, wrap, root_pos, root_yaw, knot_u, knot_t,
                           synced, span_begin, span_end, traj, first, count, t0, frame_time,
                           step, rows, held, move, facing, heading, deadzone, slot_time, delta,
                           slot_clip, weight_mid, dt)


@njit(cache=True)
def direction_step_bound(b, step_dt):
    """direction_step_into on bound arguments (`bind_direction_step`) and step_dt."""
    direction_step_into(
        b.direction, b.w, b.spring, b.spring_rate, b.halflife, b.around, b.around_dir, b.phase,
        b.times, b.prev_times, b.wrap, b.root_pos, b.root_yaw, b.knot_u, b.knot_t, b.synced,
        b.span_begin, b.span_end, b.traj, b.first, b.count, b.t0, b.frame_time, b.step, b.rows,
        b.held, b.move, b.facing, b.heading, b.deadzone, b.slot_time, b.delta, b.slot_clip,
        b.weight_mid, b.dt, step_dt)


_POSED = bundler((
    "slot_rot", "slot_pos", "src_contacts", "k", "rows", "held", "rot", "pos", "clip_rot",
    "clip_pos", "contacts", "root_pos", "root_yaw", "phase", "times", "w", "frames_rot",
    "frames_pos", "first", "count", "t0", "frame_time", "body_root", "knot_u", "stance",
    "labels"))


@njit(cache=True)
def bind_posed(slot_rot, slot_pos, src_contacts, k, rows, held, rot, pos, clip_rot, clip_pos,
               contacts, root_pos, root_yaw, phase, times, w, frames_rot, frames_pos, first,
               count, t0, frame_time, body_root, knot_u, stance, labels):
    """posed_into's arguments bound for `posed_bound`."""
    return _POSED(slot_rot, slot_pos, src_contacts, k, rows, held, rot, pos, clip_rot,
                  clip_pos, contacts, root_pos, root_yaw, phase, times, w, frames_rot,
                  frames_pos, first, count, t0, frame_time, body_root, knot_u, stance, labels)


@njit(cache=True)
def posed_bound(b):
    """posed_into on bound arguments (`bind_posed`)."""
    posed_into(b.slot_rot, b.slot_pos, b.src_contacts, b.k, b.rows, b.held, b.rot, b.pos,
               b.clip_rot, b.clip_pos, b.contacts, b.root_pos, b.root_yaw, b.phase, b.times,
               b.w, b.frames_rot, b.frames_pos, b.first, b.count, b.t0, b.frame_time,
               b.body_root, b.knot_u, b.stance, b.labels)


@njit(cache=True)
def direction_step_posed_bound(b, p, step_dt):
    """`direction_step_bound` then `posed_bound` of the same source: stepped and posed in one
    call (nothing between the two reads or writes what the other does)."""
    direction_step_bound(b, step_dt)
    posed_bound(p)
