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
The node's own ROS parameters, without rclpy (so the YAML and docs are tested anywhere).

The physical parameters are :data:`corexy_sim.model.params.PARAMETER_NAMES`; this
module adds the node's (timer, real-time factor, watchdog, ...) and says which
parameters are read-only and which have a range.
"""

from typing import Any, Dict, NamedTuple, Optional, Tuple

from corexy_sim.model.params import PARAMETER_NAMES


class NodeParameter(NamedTuple):
    """One node parameter: default (its type is the parameter's), text, rules."""

    default: Any
    description: str
    read_only: bool = False
    #: Inclusive (low, high) for a FloatingPointRange / IntegerRange, or None.
    limits: Optional[Tuple[float, float]] = None
    #: When a change takes effect (for the docs): 'now', 'reset' or 'start'.
    effect: str = 'now'


#: Core parameters fixed at start: time_step is the stepping grid of the stepper.
#: Every other physical parameter may change while running (the device takes
#: any validated set; the state carries on).
READ_ONLY_CORE = ('time_step',)

#: Ranges where a physical bound is obvious; CoreXYParams validates the rest
#: (> 0, kinetic <= static, min < max, ...) and gives the reason.
CORE_RANGES: Dict[str, Tuple[Tuple[float, float], ...]] = {
    name: ((0.0, 10.0),) for name in PARAMETER_NAMES if name.startswith('mu_')}
CORE_RANGES.update(belt_tension_1=((0.0, 1.0e4),), belt_tension_2=((0.0, 1.0e4),))

NODE_PARAMETERS: Dict[str, NodeParameter] = {
    'solver': NodeParameter(
        'exact', "solver: 'exact' (velocity-level, MODEL.md) or 'article' (AB2)",
        effect='reset'),
    'timer_period': NodeParameter(
        0.004, 'period of the stepping loop [s]; each tick advances every due step',
        read_only=True, limits=(0.0001, 0.1), effect='start'),
    'real_time_factor': NodeParameter(
        1.0, 'sim seconds per wall second [1]', limits=(0.001, 1000.0)),
    'max_catch_up_steps': NodeParameter(
        1000, 'most steps one tick advances; the excess is dropped and counted [steps]',
        limits=(1, 100000)),
    'lockstep': NodeParameter(
        False, 'advance only on ~/step requests (deterministic controller tests)'),
    'lockstep_steps': NodeParameter(
        1, 'steps one ~/step call advances (one control period) [steps]',
        limits=(1, 100000)),
    'command_timeout': NodeParameter(
        0.5, 'command watchdog [s]: no good command for this long gives 0 V; 0 disables; '
        'counts sim time in lockstep', limits=(0.0, 3600.0)),
    'publish_clock': NodeParameter(False, 'publish sim time on /clock every step'),
    'frame_id': NodeParameter(
        'corexy_base', 'frame of pose, twist and markers', read_only=True, effect='start'),
    'joint_commands_topic': NodeParameter(
        'joint_commands', 'topic of the sensor_msgs/JointState commands (effort = motor '
        'voltage [V] by joint name; the joint_commands_topic of JointStateTopicSystem)',
        read_only=True, effect='start'),
    'joint_states_topic': NodeParameter(
        'joint_states', 'topic of the sensor_msgs/JointState output (motors and axes; '
        'the joint_states_topic of JointStateTopicSystem)', read_only=True, effect='start'),
    'initial_x': NodeParameter(0.0, 'collar x at start and after ~/reset [m]', effect='reset'),
    'initial_y': NodeParameter(0.0, 'collar y at start and after ~/reset [m]', effect='reset'),
    'diagnostics_period': NodeParameter(
        1.0, 'period of /diagnostics [s]', read_only=True, limits=(0.01, 60.0),
        effect='start'),
    'marker_period': NodeParameter(
        1.0 / 30.0, 'period of the RViz markers [s]; 0 disables', read_only=True,
        limits=(0.0, 10.0), effect='start'),
    # The sensor model of the published state (corexy_sim.model.measurement); all zero is ideal.
    'encoder_counts': NodeParameter(
        0, 'motor encoder counts per revolution; the pose comes from the quantized angles; '
        '0 disables', read_only=True, limits=(0, 10000000), effect='start'),
    'position_noise': NodeParameter(
        0.0, 'standard deviation of the published collar position noise [m]', read_only=True,
        limits=(0.0, 1.0), effect='start'),
    'velocity_noise': NodeParameter(
        0.0, 'standard deviation of the published collar velocity noise [m/s]',
        read_only=True, limits=(0.0, 10.0), effect='start'),
    'current_noise': NodeParameter(
        0.0, 'standard deviation of the published motor current noise [A]', read_only=True,
        limits=(0.0, 100.0), effect='start'),
    'noise_seed': NodeParameter(
        0, 'seed of the noise generator (the same seed gives the same noise)', read_only=True,
        limits=(0, 2147483647), effect='start'),
}
