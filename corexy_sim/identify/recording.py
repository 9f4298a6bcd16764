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
One recorded run of a machine, as identification reads it, whatever it came from.

A rosbag2 folder (sim_node's topics or a real machine's) and a CSV file are
both read into a :class:`Recording`: samples on one time base, the voltage
applied over each sample interval, and what was measured.  Quantities that a
recording does not carry are ``None``, never zeros.
"""

from dataclasses import dataclass, field
from typing import Dict, Optional

import numpy as np


@dataclass(frozen=True)
class Recording:
    """
    One run: time stamps, applied voltages and measured positions, SI units.

    Every array has shape (n,) and dtype float64, one entry per sample.

    :param source: where it was read from (a path, with the topic names used)
    :param t: sample times [s], strictly increasing (need not be evenly spaced)
    :param v1: motor 1 voltage [V] applied from ``t[k]`` until ``t[k + 1]``
        (held from the latest command message at or before ``t[k]``)
    :param v2: motor 2 voltage [V], likewise
    :param theta_1: measured motor 1 angle [rad] at ``t[k]`` (the encoder), or None
    :param theta_2: measured motor 2 angle [rad] at ``t[k]``, or None
    :param x: measured collar x [m] at ``t[k]`` (e.g. ``collar/pose``), or None
    :param y: measured collar y [m] at ``t[k]``, or None
    :param meta: what the reader learnt on the way (topics found, drops, the
        time step it inferred), for the report
    """

    source: str
    t: np.ndarray
    v1: np.ndarray
    v2: np.ndarray
    theta_1: Optional[np.ndarray] = None
    theta_2: Optional[np.ndarray] = None
    x: Optional[np.ndarray] = None
    y: Optional[np.ndarray] = None
    meta: Dict[str, object] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0
