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
The /diagnostics status of a device and its stepping loop, without rclpy.

:func:`diagnostic_status` decides level, message and key/values from a state
and the loop statistics; :func:`fill_diagnostics` puts them in a
diagnostic_msgs/DiagnosticArray made by a :class:`~corexy_sim.ros.messages.Backend`.
"""

import math
from typing import Any, Mapping, Tuple

from corexy_sim.ros.messages import Backend, set_stamp, stamp_ns
from corexy_sim.ros.topics import DIAGNOSTICS_TYPE


#: diagnostic_msgs/DiagnosticStatus levels.
DIAG_OK, DIAG_WARN, DIAG_ERROR = 0, 1, 2


def diagnostic_status(state: Any, stats: Mapping[str, Any]) -> Tuple[int, str,
                                                                     Tuple[Tuple[str, str], ...]]:
    """
    Summarize the device and its loop for /diagnostics.

    :param state: a device or snapshot
    :param stats: loop statistics, e.g. ``step_rate`` [steps/s], ``dropped_steps``,
        ``rejected_commands``, ``watchdog`` (bool: timed out), ``paused`` (bool)
    :returns: (level, message, key/value pairs as strings)
    """
    level, problems = DIAG_OK, []
    if state.saturated:
        level, problems = DIAG_WARN, problems + ['voltage saturated']
    if stats.get('watchdog'):
        level, problems = DIAG_WARN, problems + ['command timeout: voltages zeroed']
    if stats.get('dropped_steps_recent'):
        level, problems = DIAG_WARN, problems + ['dropped steps']
    if any(getattr(state, n) for n in ('at_x_min', 'at_x_max', 'at_y_min', 'at_y_max')):
        problems = problems + ['at travel limit']
    message = '; '.join(problems) if problems else 'ok'
    values = [(key, _fmt(value)) for key, value in stats.items()]
    values += [('sim_time', _fmt(state.t)), ('x', _fmt(state.x)), ('y', _fmt(state.y)),
               ('v1', _fmt(state.v1)), ('v2', _fmt(state.v2)),
               ('saturated', _fmt(state.saturated))]
    values += [(name, _fmt(getattr(state, name))) for name in
               ('stuck_x', 'stuck_y', 'stuck_u', 'stuck_w', 'at_x_min', 'at_x_max',
                'at_y_min', 'at_y_max', 'torque_bound_x', 'torque_bound_y')]
    return level, message, tuple(values)


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def fill_diagnostics(backend: Backend, state: Any, stats: Mapping[str, Any],
                     name: str = '/corexy_sim', hardware_id: str = '/corexy_sim') -> Any:
    """
    Return a new diagnostic_msgs/DiagnosticArray for the state and loop stats.

    :param backend: makes the messages (rclpy or rosbags)
    :param state: a device or snapshot
    :param stats: loop statistics (see :func:`diagnostic_status`)
    :param name: the status name: the node's full name (``/ns/corexy_sim``), so
        that aggregators keep two devices apart
    :param hardware_id: the device's id (the node's full name too)
    """
    level, message, values = diagnostic_status(state, stats)
    array = backend.new(DIAGNOSTICS_TYPE)
    set_stamp(array.header.stamp, stamp_ns(state.t))
    status = backend.new('diagnostic_msgs/msg/DiagnosticStatus')
    status.level = backend.byte(level)
    status.name = name
    status.message = message
    status.hardware_id = hardware_id
    pairs = []
    for key, value in values:
        kv = backend.new('diagnostic_msgs/msg/KeyValue')
        kv.key, kv.value = key, value
        pairs.append(kv)
    status.values = pairs
    array.status = [status]
    return array
