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
An excitation as files: a scenario for ``corexy-sim run`` and a command bag for ``ros2 bag play``.

:func:`write_excitation` takes motor voltages on the time-step grid (shape
(n, 2) [V], sample k held from t = k T) and writes into a folder, complete or
not at all:

- ``excitation.csv``: the table ``t, v1, v2`` (zero-order hold);
- ``scenario.yaml``: a ``corexy-sim run`` scenario of that input with the
  parameters it was designed for, so that ``corexy-sim run scenario.yaml --bag``
  gives the recording offline;
- ``bag/``: a rosbag2 (MCAP) of command messages on one topic
  (:data:`COMMAND_KINDS`): ``ros2 bag play DIR/bag`` drives sim_node or a real
  machine with them, and ``ros2 bag record`` of its states is the recording to
  identify.  One message per time step: the node's watchdog never trips, and
  with ``lockstep`` and ``step_on_command`` each message advances the node by
  exactly one step, so the node applies the excitation sample by sample
  whatever the load (``identify.launch.py lockstep:=true``).  The bag starts
  with :data:`LEAD_IN` seconds of 0 V (publishers and subscribers match
  meanwhile) and ends with 0 V.
"""

import os
from typing import Dict, Optional, Sequence, Tuple

from corexy_sim.errors import InputError, require
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline.output import check_out, StagedFolder
from corexy_sim.ros.joints import MOTOR_JOINTS
from corexy_sim.ros.topics import ARRAY_TYPE, full_name, JOINT_STATE_TYPE
import numpy as np

#: The command topics a bag can hold: kind -> (topic relative to the namespace, type).
COMMAND_KINDS: Dict[str, Tuple[str, str]] = {
    'joint_commands': ('joint_commands', JOINT_STATE_TYPE),
    'motor_voltages': ('motor_voltages', ARRAY_TYPE),
    'effort_controller': ('effort_controller/commands', ARRAY_TYPE),
}
#: 0 V before the excitation starts [s]: publishers and subscribers match meanwhile.
LEAD_IN = 1.0
#: The files :func:`write_excitation` writes.
FILES = ('excitation.csv', 'scenario.yaml', 'bag')


def check_voltages(volts: np.ndarray) -> np.ndarray:
    """
    Return the voltages as a float array of shape (n, 2), or raise.

    :raises InputError: if not of that shape, empty, or not finite
    """
    v = np.asarray(volts, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or not len(v):
        raise InputError('excitation', f'shape {v.shape}', 'must have shape (n, 2) [V], n > 0')
    if not np.all(np.isfinite(v)):
        raise InputError('excitation', 'a non-finite voltage', 'every voltage must be finite')
    return v


def write_excitation(out: str, volts: np.ndarray, params: CoreXYParams,
                     kind: str = 'joint_commands', namespace: str = '', force: bool = False,
                     description: str = '', inputs: Sequence[str] = (),
                     steps_per_command: int = 1) -> Dict[str, object]:
    """
    Write an excitation as a scenario, a CSV table and a command bag into ``out``.

    :param out: the output folder (missing or empty, or replaced whole with ``force``)
    :param volts: shape (n, 2) [V]: sample k applied from k T to (k + 1) T
    :param params: the parameters it was designed for (time step T, the scenario's
        parameters)
    :param kind: a key of :data:`COMMAND_KINDS`
    :param namespace: the namespace of the node the bag drives (e.g. ``/sim``)
    :param force: replace an existing non-empty ``out``
    :param description: the scenario's description
    :param inputs: files read to make it (the params file): must stay outside ``out``
    :param steps_per_command: N: the voltage is held N steps and the bag has one command
        every N steps (``volts[0], volts[N], ...``); for a node in lockstep with
        ``lockstep_steps: N`` and ``step_on_command`` (fewer commands for a loaded
        computer to take); the table and the scenario hold the same held input
    :returns: what was written: ``{'out', 'topic', 'messages', 'duration'}``
    :raises InputError: on a bad kind or voltages
    :raises corexy_sim.offline.output.OutputError: if ``out`` cannot be used
    """
    if kind not in COMMAND_KINDS:
        raise InputError('command kind', kind, f'must be one of: {", ".join(COMMAND_KINDS)}')
    v = check_voltages(volts)
    if isinstance(steps_per_command, bool) or not isinstance(steps_per_command, int) \
            or steps_per_command < 1:
        raise InputError('steps_per_command', steps_per_command, 'must be an int >= 1')
    # Hold each N-th sample for N steps: what the node in lockstep applies.
    v = np.repeat(v[::steps_per_command], steps_per_command, axis=0)[:len(v)]
    yaml = require('yaml', 'writing scenario.yaml')
    require('rosbags.rosbag2', 'writing the command bag')
    tau = params.time_step
    real = check_out(out, force=force, inputs=inputs)
    relative, msg_type = COMMAND_KINDS[kind]
    topic = full_name(relative, namespace)
    with StagedFolder(real) as tmp:
        t = tau * np.arange(len(v))
        with open(os.path.join(tmp, 'excitation.csv'), 'w', encoding='utf-8') as f:
            f.write('t,v1,v2\n')
            np.savetxt(f, np.column_stack([t, v]), fmt='%.17g', delimiter=',')
        scenario = {
            'description': description or f'excitation of {len(v) * tau:g} s',
            'duration': float(len(v) * tau),
            'solver': 'zoh',
            'parameters': params.to_dict(),
            'initial': {'x': 0.0, 'y': 0.0},
            'input': {'csv': 'excitation.csv'},
        }
        with open(os.path.join(tmp, 'scenario.yaml'), 'w', encoding='utf-8') as f:
            yaml.safe_dump(scenario, f, sort_keys=False)
        count = _write_bag(os.path.join(tmp, 'bag'), v, tau, topic, msg_type,
                           steps_per_command)
    return {'out': real, 'topic': topic, 'messages': count, 'duration': len(v) * tau}


def _write_bag(path: str, v: np.ndarray, tau: float, topic: str, msg_type: str,
               every: int = 1, start_ns: Optional[int] = None) -> int:
    from rosbags.interfaces import Qos as RosbagsQos
    from rosbags.interfaces import (QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    from corexy_sim.offline.bag import BAG_VERSION
    from corexy_sim.ros.messages import rosbags_backend
    store = get_typestore(Stores.ROS2_JAZZY)
    new = rosbags_backend(store).new
    zero = QosTime(sec=0, nsec=0)
    qos = RosbagsQos(history=QosHistory.KEEP_LAST, depth=10,
                     reliability=QosReliability.RELIABLE,
                     durability=QosDurability.VOLATILE, deadline=zero, lifespan=zero,
                     liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
                     avoid_ros_namespace_conventions=False)
    lead = every * int(round(LEAD_IN / tau / every))
    full = np.vstack([np.zeros((lead, 2)), v, np.zeros((1, 2))])
    sent = range(0, len(full), every)
    # Bag time: the excitation's own clock from 0 (ros2 bag play keeps the spacing).
    start = 0 if start_ns is None else start_ns
    writer = Writer(path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        conn = writer.add_connection(topic, msg_type, typestore=store,
                                     offered_qos_profiles=[qos])
        if msg_type == JOINT_STATE_TYPE:
            msg = new(JOINT_STATE_TYPE)
            msg.name = list(MOTOR_JOINTS)
            # No stamp (0): the node's command-latency statistics skip it.
            msg.position = np.zeros(0)
            msg.velocity = np.zeros(0)
        else:
            msg = new(ARRAY_TYPE)
        for k in sent:
            data = np.array(full[k], dtype=np.float64)
            if msg_type == JOINT_STATE_TYPE:
                msg.effort = data
            else:
                msg.data = data
            ns = start + int(round(k * tau * 1e9))
            writer.write(conn, ns, store.serialize_cdr(msg, msg_type))
    finally:
        writer.close()
    return len(sent)
