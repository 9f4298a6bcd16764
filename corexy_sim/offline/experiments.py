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
The article's experiments (Figs. 4-7): the one definition of their inputs, tensions, durations.

The article gives the shapes but few numbers; the choices here are this
project's and are stated with each experiment.  Two sets, both defined here:

* :data:`FIGURE_EXPERIMENTS`, the experiments as the figures
  (:mod:`corexy_sim.offline.analysis`) and the shipped scenario files
  (``scenarios/*.yaml``, checked against this table by a test) run them: circles
  at 0.5 Hz for two periods, Fig. 4's five rectangular pieces, Fig. 5's ramp;
* :data:`ACCURACY_EXPERIMENTS`, short excerpts for the accuracy study and the
  benchmarks, which integrate a 1e-10 reference and time many repeats: 1 s
  long, circles at 1 Hz (a full period in that second) and Fig. 4 as two
  square waves switching every 0.25 s (more events per simulated second).

The signals are those of :mod:`corexy_sim.offline.signals`, the language of the
scenario files.
"""

from typing import Any, Dict, NamedTuple

from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import signals


class Experiment(NamedTuple):
    """One of the article's experiments: input, belt tensions [N] and duration [s]."""

    signal: signals.Signal
    belt_tension_1: float
    belt_tension_2: float
    duration: float
    description: str

    def params(self, **changes: Any) -> CoreXYParams:
        """Return Table 1 with this experiment's tensions (and ``changes``, by name)."""
        return CoreXYParams(belt_tension_1=self.belt_tension_1,
                            belt_tension_2=self.belt_tension_2, **changes)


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


#: Fig. 4's pieces as the figures run them: [t_start [s], v1 [V], v2 [V]], each outside
#: the article's dead zone (|v1 + v2| > 2.801 V and |v1 - v2| > 1.871 V at P = 1 N), then 0.
FIG4_STEPS = ((0.0, 3.0, 0.5), (1.0, 0.5, 3.0), (2.0, -3.0, -0.5), (3.0, -0.5, -3.0),
              (4.0, 0.0, 0.0))
#: Fig. 5's ramp rate on motor 1 [V/s].
FIG5_RATE = 1.0
#: Frequency of the figures' circle input [Hz] (not given in the article).
CIRCLE_FREQUENCY = 0.5
#: Duration of the figures' circle runs [s]: two periods.
CIRCLE_DURATION = 4.0

FIGURE_EXPERIMENTS: Dict[str, Experiment] = {
    'fig4_rectangular': Experiment(signals.rectangular(FIG4_STEPS), 1.0, 1.0, 5.0,
                                   'Fig. 4: piecewise rectangular input, P1 = P2 = 1 N'),
    'fig5_ramp': Experiment(signals.ramp((FIG5_RATE, 0.0)), 1.0, 1.0, 4.0,
                            f'Fig. 5: ramp v1 = {FIG5_RATE:g} V/s * t, v2 = 0, P1 = P2 = 1 N'),
    'fig6_circle': Experiment(signals.circle(2.0, CIRCLE_FREQUENCY), 1.0, 1.0, CIRCLE_DURATION,
                              'Fig. 6: circle input v0 = 2 V, P1 = P2 = 1 N'),
    'fig7a_circle': Experiment(signals.circle(1.0, CIRCLE_FREQUENCY), 2.0, 2.0,
                               CIRCLE_DURATION, 'Fig. 7a: circle input v0 = 1 V, P1 = P2 = 2 N'),
    'fig7b_circle': Experiment(signals.circle(1.0, CIRCLE_FREQUENCY), 3.0, 3.0,
                               CIRCLE_DURATION, 'Fig. 7b: circle input v0 = 1 V, P1 = P2 = 3 N'),
}

#: The short excerpts of the accuracy study and the benchmarks (see the module docstring):
#: ``fig5_ramp`` runs 3.5 s so that v1 crosses the single-motor breakaway 1.4665 V (after
#: 1.47 s) and the article's bounds on |v1 - v2| and |v1 + v2| (after 1.87 s and 2.80 s).
ACCURACY_EXPERIMENTS: Dict[str, Experiment] = {
    'fig4_rectangular': Experiment(square_waves(), 1.0, 1.0, 1.0,
                                   'Fig. 4: rectangular 4 V / 1 s and 1 V / 0.5 s'),
    'fig5_ramp': Experiment(signals.ramp((FIG5_RATE, 0.0)), 1.0, 1.0, 3.5,
                            'Fig. 5: v1 = 1 V/s * t, v2 = 0'),
    'fig6_circle': Experiment(signals.circle(2.0, 1.0), 1.0, 1.0, 1.0,
                              'Fig. 6: circle v0 = 2 V, 1 Hz, P = 1 N'),
    'fig7a_circle': Experiment(signals.circle(1.0, 1.0), 2.0, 2.0, 1.0,
                               'Fig. 7a: circle v0 = 1 V, 1 Hz, P = 2 N'),
    'fig7b_circle': Experiment(signals.circle(1.0, 1.0), 3.0, 3.0, 1.0,
                               'Fig. 7b: circle v0 = 1 V, 1 Hz, P = 3 N'),
}
