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
corexy_sim: a virtual CoreXY machine with dry friction and the coupled dead zone.

The public API (numpy only)::

    from corexy_sim import CoreXYParams, CoreXYDevice, BatchDevices

The rooms, lowest first: :mod:`corexy_sim.errors`, :mod:`corexy_sim.model`
(parameters, kinematics, friction, dynamics, dead zone, measurement),
:mod:`corexy_sim.solvers`, :mod:`corexy_sim.device` and :mod:`corexy_sim.batch`;
then :mod:`corexy_sim.ros` (the node, which alone imports rclpy) and
:mod:`corexy_sim.offline` (scenarios, bags, figures, the ``corexy-sim`` CLI).
"""

from corexy_sim.batch import BatchDevices
from corexy_sim.device import CoreXYDevice, DeviceState, Trajectory
from corexy_sim.errors import CoreXYError, InputError, MissingExtra, ParameterError
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers import DEFAULT_SOLVER, SOLVERS

__all__ = ['BatchDevices', 'CoreXYDevice', 'CoreXYError', 'CoreXYParams', 'DEFAULT_SOLVER',
           'DeviceState', 'InputError', 'MissingExtra', 'ParameterError', 'SOLVERS',
           'Trajectory']
__version__ = '0.1.0'
