"""kernels/spring.py: the one home of the springs, smoothstep and wrap_angle."""
import math

import numpy as np

from locomotion.kernels import spring as S


def test_spring_decay_is_exact_for_any_step():
    x, v = 0.3, -1.0
    one = S.spring_decay(x, v, 0.1, 0.2)
    a = S.spring_decay(x, v, 0.1, 0.1)
    two = S.spring_decay(a[0], a[1], 0.1, 0.1)
    assert np.allclose(one, two, rtol=0, atol=1e-14)
    late = S.spring_decay(x, v, 0.1, 3.0)
    assert abs(late[0]) < 1e-6 and abs(late[1]) < 1e-5


def test_snap_is_exact_zero_once_value_and_rate_are_below_it():
    assert S.spring_decay_snap(0.3, -1.0, 0.1, 0.2) == S.spring_decay(0.3, -1.0, 0.1, 0.2)
    assert S.spring_decay_snap(0.3, -1.0, 0.1, 30.0) == (0.0, 0.0)
    assert S.spring_decay_snap(5e-324, -5e-324, 0.1, 1 / 60) == (0.0, 0.0)
    x, v = S.spring_decay_snap(1e-10, 1e-3, 0.1, 1 / 60)   # still moving: not snapped
    assert x != 0.0 and v != 0.0


def test_smoothstep_and_wrap_angle():
    assert [S.smoothstep(u) for u in (-1.0, math.nan, 0.5, 2.0)] == [0.0, 0.0, 0.5, 1.0]
    assert S.wrap_angle(math.pi) == -math.pi
    assert abs(S.wrap_angle(3 * math.pi + 0.1) - (-math.pi + 0.1)) < 1e-12
    assert S.wrap_angle.py_func(7.0) == S.wrap_angle(7.0)
