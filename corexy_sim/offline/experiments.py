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
The article's experiments (Figs. 4-7) as input signals with their tensions and durations.

The article gives the shapes but few numbers; the choices here are this
project's and are stated with each experiment.  The signals are those of
:mod:`corexy_sim.offline.signals`, so the scenario files, the figures and the accuracy
study all speak the same language.
"""

from typing import NamedTuple

from corexy_sim.offline import signals


class Experiment(NamedTuple):
    """One of the article's experiments: input, belt tensions [N] and duration [s]."""

    signal: signals.Signal
    belt_tension_1: float
    belt_tension_2: float
    duration: float
    description: str


def square_waves(amplitude_1: float = 4.0, amplitude_2: float = 1.0, period_1: float = 1.0,
                 period_2: float = 0.5, duration: float = 1.0) -> signals.ZeroOrderHold:
    """
    Return Fig. 4's piecewise rectangular voltages: two square waves, + first.

    With the defaults the four levels give v1 + v2 and v1 - v2 in {+-3, +-5} V,
    all beyond the article's bounds 2.801 V and 1.871 V (Eq. 58 at P1 = P2 = 1 N)
    and outside the exact holding set too, as the article requires ("the applied
    torque values fall outside the dead zone range").

    :param amplitude_1: motor 1 amplitude [V] (likewise amplitude_2)
    :param period_1: motor 1 period [s] (likewise period_2); the jumps are the
        multiples of both half periods up to ``duration`` [s]
    """
    h1, h2 = 0.5 * period_1, 0.5 * period_2
    times = sorted({round(k * h, 12) for h in (h1, h2)
                    for k in range(int(duration / h) + 1) if k * h < duration})
    rows = []
    for t in times:
        v1 = amplitude_1 if int(round(t / h1, 9)) % 2 == 0 else -amplitude_1
        v2 = amplitude_2 if int(round(t / h2, 9)) % 2 == 0 else -amplitude_2
        rows.append((t, v1, v2))
    return signals.rectangular(rows)


def experiments() -> dict:
    """
    Return the article's experiments by name.

    ``fig4_rectangular`` (P = 1 N, 1 s, :func:`square_waves`), ``fig5_ramp``
    (P = 1 N, 3.5 s, v1 rising at 1 V/s: it crosses the exact single-motor
    breakaway 1.4665 V after 1.47 s and the article's bounds on |v1 - v2| and
    |v1 + v2| after 1.87 s and 2.80 s), ``fig6_circle`` (P = 1 N, v0 = 2 V),
    ``fig7a_circle`` (P = 2 N, v0 = 1 V) and ``fig7b_circle`` (P = 3 N,
    v0 = 1 V), the circles at 1 Hz for 1 s (the article gives no frequency; 1 Hz
    is slow against the mechanical time constants of about 55 ms).
    """
    return {
        'fig4_rectangular': Experiment(square_waves(), 1.0, 1.0, 1.0,
                                       'Fig. 4: rectangular 4 V / 1 s and 1 V / 0.5 s'),
        'fig5_ramp': Experiment(signals.ramp((1.0, 0.0)), 1.0, 1.0, 3.5,
                                'Fig. 5: v1 = 1 V/s * t, v2 = 0'),
        'fig6_circle': Experiment(signals.circle(2.0, 1.0), 1.0, 1.0, 1.0,
                                  'Fig. 6: circle v0 = 2 V, 1 Hz, P = 1 N'),
        'fig7a_circle': Experiment(signals.circle(1.0, 1.0), 2.0, 2.0, 1.0,
                                   'Fig. 7a: circle v0 = 1 V, 1 Hz, P = 2 N'),
        'fig7b_circle': Experiment(signals.circle(1.0, 1.0), 3.0, 3.0, 1.0,
                                   'Fig. 7b: circle v0 = 1 V, 1 Hz, P = 3 N'),
    }
