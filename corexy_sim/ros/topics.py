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
The node's topics in one table, without rclpy.

:data:`TOPICS` names every topic the node subscribes or publishes: its name
(relative to the node's namespace unless it starts with ``/``), message type,
QoS, rate and, for the per-step topics, the :class:`~corexy_sim.ros.messages.MessageSet`
attribute holding its message.  Everything else is derived from it: the node's
publishers, the offline bag writer's connections and offered QoS, the
recorder's QoS override file ``config/record_qos.yaml``
(:func:`record_qos_yaml`), the topic list ``.ci/ros_tests.sh`` checks in a bag
(``python3 -m corexy_sim.ros.topics --bag-topics``) and the README's topics
table (:func:`markdown_table`).  A test checks that the shipped copies agree.

``python3 -m corexy_sim.ros.topics --record-qos`` prints the override file,
``--record-topics`` what ``launch/record.launch.py`` records (both take
``--namespace NS``; the latter ``--stack`` for the names under
``launch/control.launch.py``), ``--markdown`` the README table.
"""

import argparse
import sys
from typing import List, NamedTuple, Optional, Tuple

POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
TWIST_TYPE = 'geometry_msgs/msg/TwistStamped'
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
MARKERS_TYPE = 'visualization_msgs/msg/MarkerArray'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'


class Qos(NamedTuple):
    """
    A QoS profile in the words of rosbag2's override files.

    :param reliability: ``reliable`` or ``best_effort``
    :param depth: keep-last queue depth [messages]
    :param history: ``keep_last`` (the node uses nothing else)
    :param durability: ``volatile`` (the node uses nothing else)
    """

    reliability: str
    depth: int
    history: str = 'keep_last'
    durability: str = 'volatile'

    def describe(self) -> str:
        """Return e.g. ``reliable, keep last 1000`` for the README."""
        return f"{self.reliability.replace('_', ' ')}, keep last {self.depth}"


#: Per-step topics: reliable and deep (1 s of steps) so that ``ros2 bag record``
#: and a slow subscriber get every step, also when one tick publishes a burst.
PER_STEP_QOS = Qos('reliable', 1000)
#: The slow topics (diagnostics, markers): the usual reliable, depth 10.
SLOW_QOS = Qos('reliable', 10)
#: Commands: a best-effort subscription matches reliable and best-effort
#: publishers alike.  The stepping thread takes every waiting command at each
#: tick (the newest wins), so depth costs nothing in latency; it is deep so that
#: a flood of bad messages between two ticks cannot push a good one out.
COMMAND_QOS = Qos('best_effort', 1000)
#: The hardware-interface state: only the newest matters to its reader.
HARDWARE_QOS = Qos('reliable', 10)


class Topic(NamedTuple):
    """
    One topic of the node.

    :param name: relative to the node's namespace, or absolute (``/clock``)
    :param msg_type: ``pkg/msg/Name``
    :param direction: ``out`` (the node publishes) or ``in`` (it subscribes)
    :param qos: offered QoS (out) or requested QoS (in)
    :param rate: when it is published, in words (README)
    :param description: contents and units (README)
    :param attribute: the :class:`~corexy_sim.ros.messages.MessageSet` attribute
        holding the message of a per-step topic; None for the others
    :param condition: the node parameter that switches the topic on (a bool, or a
        rate where 0 is off), or ''
    :param name_parameter: the read-only node parameter that renames the topic
        (its default is ``name``), or ''
    """

    name: str
    msg_type: str
    direction: str
    qos: Qos
    rate: str
    description: str
    attribute: Optional[str] = None
    condition: str = ''
    name_parameter: str = ''

    @property
    def per_step(self) -> bool:
        """Return True for a topic published after every step."""
        return self.attribute is not None


#: Every topic of the node, in the README's order.
TOPICS: Tuple[Topic, ...] = (
    Topic('motor_voltages', ARRAY_TYPE, 'in', COMMAND_QOS, 'any',
          '`data = [v1, v2]` [V] (forward_command_controller convention)'),
    Topic('collar/pose', POSE_TYPE, 'out', PER_STEP_QOS, 'every step (1 kHz)',
          'collar (x, y, 0) [m] in `frame_id`', attribute='pose'),
    Topic('collar/twist', TWIST_TYPE, 'out', PER_STEP_QOS, 'every step',
          '(dx, dy, 0) [m/s]', attribute='twist'),
    Topic('joint_commands', JOINT_STATE_TYPE, 'in', COMMAND_QOS, 'any',
          'JointStateTopicSystem commands: `effort` = motor voltage [V] of `motor_1` / '
          '`motor_2`, matched by `name`; a motor left out keeps its voltage; position and '
          'velocity empty (name: parameter `joint_commands_topic`)',
          name_parameter='joint_commands_topic'),
    Topic('joint_states', JOINT_STATE_TYPE, 'out', PER_STEP_QOS, 'every step',
          '`motor_1`, `motor_2`: angle [rad], rate [rad/s], effort = applied voltage [V]; '
          '`gantry_y`, `collar_x`: y, x [m], [m/s], effort = the belt force the motors '
          'apply along the axis, (B v)/r [N] (name: parameter `joint_states_topic`)',
          attribute='joint_states', name_parameter='joint_states_topic'),
    Topic('hardware_joint_states', JOINT_STATE_TYPE, 'out', HARDWARE_QOS,
          '`hardware_states_rate` of sim time (off by default; the control launch: the '
          "controller manager's `update_rate`)",
          'the `joint_states` message, for a ros2_control hardware interface that reads '
          'it once per control cycle (JointStateTopicSystem): the newest state of the first '
          'tick reaching each multiple of 1/rate (name: parameter `hardware_states_topic`)',
          condition='hardware_states_rate', name_parameter='hardware_states_topic'),
    Topic('motor_currents', ARRAY_TYPE, 'out', PER_STEP_QOS, 'every step',
          '[i1, i2] [A]; `layout.dim[0].label` "motor_1,motor_2"',
          attribute='motor_currents'),
    Topic('dead_zone', ARRAY_TYPE, 'out', PER_STEP_QOS, 'every step',
          '`layout.dim[0].label` lists the entries: stuck_x, stuck_y, stuck_u, stuck_w '
          '(1/0), tau_x, tau_y [N m], torque_bound_x/y [N m], voltage_bound_sum/diff [V], '
          'friction_x/y [N m], saturated (1/0), v1, v2 (applied) [V]',
          attribute='dead_zone'),
    Topic('/diagnostics', DIAGNOSTICS_TYPE, 'out', SLOW_QOS, '1 Hz (`diagnostics_period`)',
          "status named by the node's full name: step_rate [steps/s], steps, dropped_steps, "
          'dropped_steps_recent, max_steps_per_tick, accepted/rejected_commands, '
          'last_reject_reason, watchdog, watchdog_trips, watchdog_trip_age [s] (age of the '
          'last good command when the watchdog last tripped), paused, lockstep, sim_time, x, y, '
          'v1, v2, saturated, stuck_*, at_*, command_latency_mean/max [s] and _count (stamped '
          'JointState commands of the period: stamp to the first tick stepping with it); '
          'level WARN on saturation, watchdog or recent drops'),
    Topic('markers', MARKERS_TYPE, 'out', SLOW_QOS, '30 Hz (`marker_period`)',
          'frame, gantry, collar, both belts (RViz)'),
    Topic('/clock', CLOCK_TYPE, 'out', PER_STEP_QOS, 'every step, only with `publish_clock`',
          'sim time', attribute='clock', condition='publish_clock'),
)

#: Topics by name.
BY_NAME = {t.name: t for t in TOPICS}
#: Topics only the live node has: an offline run has no hardware interface to feed.
LIVE_ONLY = ('hardware_joint_states',)
#: The topics every run publishes, live or offline (the offline bag's connections);
#: the node has :data:`LIVE_ONLY` besides.
PUBLISHED: Tuple[Topic, ...] = tuple(t for t in TOPICS
                                     if t.direction == 'out' and t.name not in LIVE_ONLY)
#: The topics published after every step unconditionally (the hot path's list).
PER_STEP: Tuple[Topic, ...] = tuple(t for t in PUBLISHED if t.per_step and not t.condition)
#: The topic the voltage commands arrive on.
COMMAND = BY_NAME['motor_voltages']
#: The topic the JointState (ros2_control) commands arrive on.
JOINT_COMMAND = BY_NAME['joint_commands']
#: The JointState for a hardware interface, at its control rate.
HARDWARE_STATES = BY_NAME['hardware_joint_states']
#: The slow and the conditional outputs, for the code that publishes them.
DIAGNOSTICS = BY_NAME['/diagnostics']
MARKERS = BY_NAME['markers']
CLOCK = BY_NAME['/clock']


#: The node's topic names under ``launch/control.launch.py``, by name parameter: the
#: stack's hardware interface talks to the node on ``sim/...``, and ``joint_states`` is
#: joint_state_broadcaster's (250 Hz, the controller manager's copy), not the node's.
STACK_NAMES = {'joint_commands_topic': 'sim/joint_commands',
               'joint_states_topic': 'sim/joint_states',
               # What the hardware interface reads, once per control cycle.
               'hardware_states_topic': 'sim/hardware_joint_states'}


def topic_name(topic: Topic, stack: bool = False) -> str:
    """
    Return a topic's name as the node uses it, relative unless absolute.

    :param topic: one of :data:`TOPICS`
    :param stack: True for the names ``launch/control.launch.py`` gives the node
        (:data:`STACK_NAMES`), False for the node's defaults
    """
    return STACK_NAMES.get(topic.name_parameter, topic.name) if stack else topic.name


def full_name(name: str, namespace: str = '') -> str:
    """
    Return the absolute name of a node topic.

    :param name: relative (``collar/pose``) or absolute (``/clock``) name
    :param namespace: the node's namespace, e.g. ``''`` or ``/machine_1``
    """
    if name.startswith('/'):
        return name
    ns = namespace.strip('/')
    return '/' + (ns + '/' if ns else '') + name


def recorded(topics: Tuple[Topic, ...] = PUBLISHED) -> List[Topic]:
    """Return the per-step published topics: those a recorder needs a deep queue for."""
    return [t for t in topics if t.direction == 'out' and t.per_step]


def record_qos_yaml(namespace: str = '') -> str:
    """
    Return the ``ros2 bag record --qos-profile-overrides-path`` file for the node's topics.

    The recorder's reader QoS is the node's offered QoS: a deep reliable queue on
    every per-step topic, so a busy machine does not make it lose steps.  A topic
    the node can be given another name (``joint_states_topic``) has an entry under
    its default name and under its name in ``launch/control.launch.py``
    (``sim/joint_states``); entries of topics not recorded are ignored by rosbag2.

    :param namespace: the node's namespace (the file holds absolute names)
    """
    where = f'namespace {namespace.strip("/")!r}' if namespace.strip('/') else 'no namespace'
    option = f' --namespace {namespace.strip("/")}' if namespace.strip('/') else ''
    lines = ['# QoS overrides for `ros2 bag record --qos-profile-overrides-path`: the recorder',
             "# keeps a reader queue as deep as the node's, so a busy machine does not make it",
             '# lose steps of the 1 kHz topics.  Generated from corexy_sim/ros/topics.py',
             f'# (python3 -m corexy_sim.ros.topics --record-qos{option}); {where}; the',
             "# sim/ names are the node's under launch/control.launch.py."]
    names: List[str] = []
    for t in recorded():
        for stack in (False, True):
            name = full_name(topic_name(t, stack), namespace)
            if name not in names:
                names.append(name)
                q = t.qos
                lines.append(f'{name}: {{history: {q.history}, depth: {q.depth}, '
                             f'reliability: {q.reliability}, durability: {q.durability}}}')
    return '\n'.join(lines) + '\n'


def record_topics(namespace: str = '', stack: bool = False) -> List[str]:
    """
    Return the absolute names ``launch/record.launch.py`` records.

    The node's per-step topics (not ``/clock``, which only ``publish_clock``
    switches on), its two command topics and ``/diagnostics`` (whose ``steps``
    tell how many steps a recording should hold).

    :param namespace: the node's namespace
    :param stack: True under ``launch/control.launch.py``: the node's JointState
        topics are ``sim/joint_states`` and ``sim/joint_commands`` there
    """
    chosen = [t for t in recorded() if not t.condition] + [COMMAND, JOINT_COMMAND, DIAGNOSTICS]
    return [full_name(topic_name(t, stack), namespace) for t in chosen]


def markdown_table() -> str:
    """Return the README's topics table (Markdown, one row per topic)."""
    rows = ['| topic | type | direction | QoS | rate | contents, units |',
            '|---|---|---|---|---|---|']
    for t in TOPICS:
        qos = t.qos.describe()
        if t is COMMAND:
            qos += ' (matches reliable and best-effort publishers)'
        msg_type = t.msg_type.replace('/msg/', '/')
        rows.append(f'| `{t.name}` | {msg_type} | {t.direction} | {qos} | {t.rate} '
                    f'| {t.description} |')
    return '\n'.join(rows) + '\n'


def main(argv: Optional[List[str]] = None) -> int:
    """Print a derived copy of the table (for scripts, CI and the docs)."""
    parser = argparse.ArgumentParser(prog='python3 -m corexy_sim.ros.topics',
                                     description=__doc__.split('\n\n')[0].strip())
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument('--record-qos', action='store_true',
                      help='the recorder QoS override file (config/record_qos.yaml)')
    what.add_argument('--bag-topics', action='store_true',
                      help='absolute names of the per-step topics a bag of a run holds')
    what.add_argument('--record-topics', action='store_true',
                      help='absolute names launch/record.launch.py records, one a line')
    what.add_argument('--markdown', action='store_true', help="the README's topics table")
    parser.add_argument('--namespace', default='', help='node namespace (default none)')
    parser.add_argument('--stack', action='store_true',
                        help='with --record-topics: the names under launch/control.launch.py')
    args = parser.parse_args(argv)
    if args.record_qos:
        sys.stdout.write(record_qos_yaml(args.namespace))
    elif args.record_topics:
        sys.stdout.write(''.join(name + '\n' for name in
                                 record_topics(args.namespace, args.stack)))
    elif args.bag_topics:
        sys.stdout.write(''.join(full_name(t.name, args.namespace) + '\n' for t in recorded()))
    else:
        sys.stdout.write(markdown_table())
    return 0


if __name__ == '__main__':
    sys.exit(main())
