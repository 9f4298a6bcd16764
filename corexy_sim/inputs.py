# Copyright 2026 The corexy_sim Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The article's experiments (Section 4, Figs. 4-7) as motor voltage inputs.

Every input is a :class:`VoltageInput`: call it with a time t [s] to get the
motor voltages (v1, v2) [V]; :meth:`VoltageInput.discontinuities` lists the
times where it jumps (an integrator of the exact physics restarts there).
Inputs are right-continuous: at a jump time the new value applies.

The article gives no amplitudes, periods, slopes or frequencies for Figs. 4-7
except v0 and the belt tensions of Figs. 6-7; the defaults chosen here are
documented on each function and in :data:`EXPERIMENTS`.
"""

import math
from typing import Callable, NamedTuple, Optional, Tuple

Voltages = Tuple[float, float]

#: Relative guard for the piece index of a piecewise input, so that t = k T
#: computed in floating point lands on the piece it names (0.75 vs 0.7499999...).
_PIECE_GUARD = 1e-9


class VoltageInput:
    """
    A motor voltage input t [s] -> (v1, v2) [V] with its jump times.

    :param function: t [s] -> (v1, v2) [V]
    :param jump_period: the input can only jump at integer multiples of this
        time [s] (None: it is continuous)
    :param name: a short label
    """

    def __init__(self, function: Callable[[float], Voltages],
                 jump_period: Optional[float] = None, name: str = ''):
        self._function = function
        self.jump_period = jump_period
        self.name = name

    def __call__(self, t: float) -> Voltages:
        """Return the motor voltages (v1, v2) [V] at time t [s]."""
        return self._function(t)

    def discontinuities(self, t_end: float) -> Tuple[float, ...]:
        """Return the jump times in the open interval (0, t_end) [s], ascending."""
        if self.jump_period is None:
            return ()
        n = int(math.floor(t_end / self.jump_period * (1.0 + _PIECE_GUARD)))
        times = tuple(k * self.jump_period for k in range(1, n + 1))
        return tuple(t for t in times if t < t_end * (1.0 - _PIECE_GUARD))


def _square(t: float, amplitude: float, half_period: float) -> float:
    # +amplitude on [0, h), -amplitude on [h, 2h), ... (right-continuous).
    k = math.floor(t / half_period + _PIECE_GUARD)
    return amplitude if k % 2 == 0 else -amplitude


def rectangular(amplitude_1: float = 4.0, amplitude_2: float = 1.0,
                period_1: float = 1.0, period_2: float = 0.5) -> VoltageInput:
    """
    Return piecewise rectangular voltages (Fig. 4): two square waves.

    v_k = +amplitude_k for the first half of each period_k and -amplitude_k for the
    second.  With the defaults (4 V / 1 s and 1 V / 0.5 s) the four levels give
    v1 + v2 in {+-3, +-5} V and v1 - v2 in {+-3, +-5} V, all beyond the article's
    bounds 2.801 V and 1.871 V (Eq. 58 at P1 = P2 = 1 N), and therefore outside
    the exact holding set too, as the article requires ("the applied torque
    values fall outside the dead zone range").  Jumps every 0.25 s.

    :param amplitude_1: motor 1 amplitude [V]
    :param amplitude_2: motor 2 amplitude [V]
    :param period_1: motor 1 period [s]
    :param period_2: motor 2 period [s]; the jump grid is the gcd of the half
        periods, so pick periods with a common half-period multiple
    """
    h1, h2 = 0.5 * period_1, 0.5 * period_2
    jump = _common_step(h1, h2)

    def function(t: float) -> Voltages:
        return _square(t, amplitude_1, h1), _square(t, amplitude_2, h2)

    return VoltageInput(function, jump, 'rectangular')


def _common_step(a: float, b: float) -> float:
    # The largest step s with a / s and b / s (near) integers, for the jump grid.
    for n in range(1, 1001):
        s = min(a, b) / n
        if (abs(a / s - round(a / s)) < 1e-9 * (a / s)
                and abs(b / s - round(b / s)) < 1e-9 * (b / s)):
            return s
    raise ValueError(f'periods with half periods {a!r} and {b!r} s have no common grid')


def ramp(slope: float = 1.0, delay: float = 0.0) -> VoltageInput:
    """
    Return a linearly rising motor 1 voltage with motor 2 at 0 V (Fig. 5).

    v1 = slope * max(t - delay, 0), v2 = 0.  The default 1 V/s crosses the exact
    single-motor breakaway (1.4665 V at P = 1 N) after 1.47 s and the article's
    bounds on |v1 - v2| (1.871 V) and |v1 + v2| (2.801 V) after 1.87 s and 2.80 s.

    :param slope: dv1/dt [V/s]
    :param delay: time before the ramp starts [s]
    """
    def function(t: float) -> Voltages:
        return slope * max(t - delay, 0.0), 0.0

    return VoltageInput(function, None, 'ramp')


def circle(v0: float, frequency: float = 1.0) -> VoltageInput:
    """
    Return harmonic voltages on a circle of radius v0 (Figs. 6-7).

    v1 = v0 cos(2 pi f t), v2 = v0 sin(2 pi f t).

    The article gives v0 (2 V in Fig. 6, 1 V in Fig. 7) but no frequency; the
    default 1 Hz is slow against the mechanical time constants (about 55 ms).

    :param v0: amplitude [V]
    :param frequency: f [Hz]
    """
    omega = 2.0 * math.pi * frequency

    def function(t: float) -> Voltages:
        return v0 * math.cos(omega * t), v0 * math.sin(omega * t)

    return VoltageInput(function, None, 'circle')


class Experiment(NamedTuple):
    """One of the article's experiments: input, belt tensions [N] and duration [s]."""

    signal: VoltageInput
    belt_tension_1: float
    belt_tension_2: float
    duration: float
    description: str


def experiments() -> dict:
    """
    Return the article's experiments by name, with this module's default choices.

    ``fig4_rectangular`` (P = 1 N, 1 s), ``fig5_ramp`` (P = 1 N, 3.5 s),
    ``fig6_circle`` (P = 1 N, v0 = 2 V, 1 s), ``fig7a_circle`` (P = 2 N,
    v0 = 1 V, 1 s) and ``fig7b_circle`` (P = 3 N, v0 = 1 V, 1 s).
    """
    return {
        'fig4_rectangular': Experiment(rectangular(), 1.0, 1.0, 1.0,
                                       'Fig. 4: rectangular 4 V / 1 s and 1 V / 0.5 s'),
        'fig5_ramp': Experiment(ramp(), 1.0, 1.0, 3.5, 'Fig. 5: v1 = 1 V/s * t, v2 = 0'),
        'fig6_circle': Experiment(circle(2.0), 1.0, 1.0, 1.0,
                                  'Fig. 6: circle v0 = 2 V, 1 Hz, P = 1 N'),
        'fig7a_circle': Experiment(circle(1.0), 2.0, 2.0, 1.0,
                                   'Fig. 7a: circle v0 = 1 V, 1 Hz, P = 2 N'),
        'fig7b_circle': Experiment(circle(1.0), 3.0, 3.0, 1.0,
                                   'Fig. 7b: circle v0 = 1 V, 1 Hz, P = 3 N'),
    }
