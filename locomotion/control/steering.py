"""Steering: where the character should face, how fast it may turn, and the named conditions
the state machine reads.

The heading follows the desired direction with a bounded turn rate: a critically damped
spring (`turn_halflife`) whose rate never exceeds `max_turn_rate`. `heading_step` solves the
spring exactly for a step of any length, so 30, 60 and 120 Hz follow the same curve.
The clips' own turning (a turn clip's curve) is kept as far as it goes; the difference to the
desired change is the root-yaw correction the pipeline applies.

"move" states face the input direction minus the clip's own travel direction (a walk that
drifts 3 degrees to one side still travels where the stick points); "facing" states keep
`Input.facing` and let the clip carry the character sideways or back.
"""
import math

from .transition import wrap_angle


def heading_step(error, rate, halflife, max_rate, dt):
    """(heading change, new turn rate) over dt: a critically damped spring pulls the heading
    onto the target (error rad ahead), solved exactly so any step rate follows the same curve;
    its turn rate is capped at max_rate. The spring starts and stops turning smoothly, so a
    sudden new direction does not jolt the body (a capped proportional law would)."""
    y = 2.0 * math.log(2.0) / max(halflife, 1e-5)
    j0 = -error
    j1 = rate + j0 * y
    e = math.exp(-y * dt)
    delta = error + e * (j0 + j1 * dt)
    rate = e * (rate - j1 * y * dt)
    limit = max_rate * dt
    return max(-limit, min(limit, delta)), max(-max_rate, min(max_rate, rate))


def move_heading(move):
    """Heading asked for by a move vector (x, z): atan2(x, z)."""
    return math.atan2(move[0], move[1])


def relative_sector(move, reference):
    """'forward', 'left', 'back' or 'right': where the move points relative to a heading."""
    rel = wrap_angle(move_heading(move) - reference)
    if abs(rel) <= math.pi / 4:
        return "forward"
    if abs(rel) >= 3 * math.pi / 4:
        return "back"
    return "left" if rel > 0 else "right"


def conditions(inp, heading, steering, clip_done):
    """The named booleans transitions test (machine.CONDITIONS), from input and heading."""
    moving = inp.magnitude > steering.deadzone
    locked = inp.facing is not None
    err = wrap_angle(move_heading(inp.move) - heading) if moving else 0.0
    sector = relative_sector(inp.move, inp.facing if locked else heading) if moving else "forward"
    return {
        "moving": moving, "run": bool(inp.run), "facing_locked": locked,
        "turn_left": moving and err > steering.turn_enter,
        "turn_right": moving and err < -steering.turn_enter,
        "aligned": abs(err) < steering.turn_exit,
        "move_forward": moving and sector == "forward", "move_left": moving and sector == "left",
        "move_right": moving and sector == "right", "move_back": moving and sector == "back",
        "clip_done": clip_done,
    }


def desired_heading(inp, steer, heading, travel_direction, steering):
    """The heading to turn towards: the held facing, the move direction less the clip's
    travel direction, or (no input) the current heading: the turn winds down and holds."""
    if steer == "facing" and inp.facing is not None:
        return inp.facing
    if inp.magnitude > steering.deadzone:
        return move_heading(inp.move) - travel_direction
    return heading


def step_heading(inp, steer, heading, rate, travel_direction, steering, dt):
    """(steered heading change, new turn rate) for one step."""
    target = desired_heading(inp, steer, heading, travel_direction, steering)
    return heading_step(wrap_angle(target - heading), rate, steering.turn_halflife,
                        steering.max_turn_rate, dt)
