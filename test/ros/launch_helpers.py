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
What the launch_testing tests share: the installed launch files and a test node.

* :func:`include` includes an installed launch file (``share/corexy_sim/launch``)
  with its arguments, as ``ros2 launch corexy_sim NAME ARG:=VALUE`` would;
  :func:`with_params_file` gives it a params file written from text, removed
  when the launch shuts down.
* :class:`LaunchTestCase` is the base of the tests that talk to the launched
  processes: one rclpy context, a test node (``TEST_NODE`` in ``TEST_NAMESPACE``)
  and an executor, made in ``setUpClass`` (a subclass adds its subscriptions
  after ``super().setUpClass()``) and torn down with every node added to the
  executor; :meth:`~LaunchTestCase.wait_for`, :meth:`~LaunchTestCase.spin_for`
  and :meth:`~LaunchTestCase.call` spin it (ros_helpers).
  :meth:`~LaunchTestCase.wait_for_startup` waits, up to :data:`STARTUP_TIMEOUT`,
  for a sign that the launched processes are up: a test's own deadlines then
  start from there, not from ReadyToTest (which comes as soon as the processes
  are started, tens of seconds before they publish on a loaded machine).

Import it after the test file's skips (it imports rclpy and launch); launch_test
loads a test file without its folder on ``sys.path``, so the file adds it first.
Import the module, not the class, so that launch_testing does not collect the
base class itself.
"""

import os
from typing import Any, Callable, List, Optional, Sequence
import unittest

from ament_index_python.packages import get_package_share_directory
from corexy_sim.ros.launch_actions import launch_folder
import launch
from launch.launch_description_sources import PythonLaunchDescriptionSource
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
import ros_helpers


#: Wall-clock limit [s] for launched processes to come up (python imports, DDS
#: discovery): a few seconds on an idle machine, tens of seconds at load 7-10.
STARTUP_TIMEOUT = 120.0


def node_process(executable: str) -> int:
    """
    Return the pid of this test's ``executable`` (e.g. ``sim_node``): its ROS_DOMAIN_ID.

    :raises AssertionError: unless exactly one such process runs in this domain
    """
    domain = os.environ.get('ROS_DOMAIN_ID', '')
    found = []
    for pid in filter(str.isdigit, os.listdir('/proc')):
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as f:
                argv = f.read().split(b'\0')
            with open(f'/proc/{pid}/environ', 'rb') as f:
                env = dict(item.split(b'=', 1) for item in f.read().split(b'\0') if b'=' in item)
        except OSError:  # gone meanwhile, or not ours to read
            continue
        if any(os.path.basename(a) == executable.encode() for a in argv[:2]) and \
                env.get(b'ROS_DOMAIN_ID', b'').decode() == domain:
            found.append(int(pid))
    assert len(found) == 1, f'{executable} processes in ROS_DOMAIN_ID {domain!r}: {found}'
    return found[0]


def include(launch_file: str, **arguments: str) -> Any:
    """
    Return the action that includes an installed launch file of corexy_sim.

    :param launch_file: e.g. ``'sim.launch.py'``
    :param arguments: its launch arguments, as text
    """
    path = os.path.join(get_package_share_directory('corexy_sim'), 'launch', launch_file)
    return launch.actions.IncludeLaunchDescription(
        PythonLaunchDescriptionSource(path), launch_arguments=dict(arguments).items())


def with_params_file(text: str, launch_file: str = 'sim.launch.py',
                     **arguments: str) -> List[Any]:
    """
    Return the actions that include a launch file with ``params_file:=`` a file of ``text``.

    The file is in a folder of the launch's own, removed when it shuts down.

    :param text: the params file's YAML
    :param launch_file: the installed launch file
    :param arguments: its other launch arguments
    """
    folder, cleanup = launch_folder('corexy_test_')
    path = os.path.join(folder, 'params.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        f.write(text)
    return cleanup + [include(launch_file, params_file=path, **arguments)]


class LaunchTestCase(unittest.TestCase):
    """A test node and its executor in a context of their own, for the tests of a launch."""

    #: The test node's name and namespace (its relative topic names resolve there).
    TEST_NODE = 'launch_tester'
    TEST_NAMESPACE = ''
    #: False: the test node ignores the process's ROS arguments.
    TEST_GLOBAL_ARGUMENTS = True

    @classmethod
    def setUpClass(cls) -> None:
        """Start the context, the test node ``cls.node`` and ``cls.executor``."""
        cls.context = Context()
        rclpy.init(context=cls.context)
        cls.executor = SingleThreadedExecutor(context=cls.context)
        cls.node = cls.add_node(cls.TEST_NODE, cls.TEST_NAMESPACE,
                                use_global_arguments=cls.TEST_GLOBAL_ARGUMENTS)

    @classmethod
    def add_node(cls, name: str, namespace: str = '', remaps: Optional[Sequence[str]] = None,
                 use_global_arguments: bool = True) -> Any:
        """
        Create a node in the test's context, add it to the executor and return it.

        :param name: the node's name
        :param namespace: its namespace
        :param remaps: ``['-r', 'from:=to', ...]`` (ROS command-line remappings), or None
        :param use_global_arguments: False: ignore the process's ROS arguments
        """
        node = rclpy.create_node(name, namespace=namespace, context=cls.context,
                                 use_global_arguments=use_global_arguments,
                                 cli_args=['--ros-args'] + list(remaps) if remaps else None)
        cls.executor.add_node(node)
        return node

    @classmethod
    def tearDownClass(cls) -> None:
        """Destroy every node of the executor and shut the context down."""
        nodes = cls.executor.get_nodes()
        cls.executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=cls.context)

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``predicate()`` holds or ``timeout`` [s] passes; return it."""
        return ros_helpers.wait_for(self.executor, predicate, timeout)

    def wait_for_startup(self, predicate: Callable[[], bool], what: str,
                         timeout: float = STARTUP_TIMEOUT) -> None:
        """
        Spin until ``predicate()`` holds: the sign ``what`` that the launch is up.

        :param predicate: e.g. "a message of the node arrived"
        :param what: the sign, for the failure message
        :param timeout: wall-clock limit [s]
        :raises AssertionError: if it does not hold within ``timeout``
        """
        if not self.wait_for(predicate, timeout):
            self.fail(f'not up within {timeout} s: {what}')

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` [s] of wall-clock time."""
        ros_helpers.spin_for(self.executor, seconds)

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 10.0) -> Any:
        """
        Call a service from the test node and spin until the response; return it.

        :raises AssertionError: if the service does not appear or answer within ``timeout`` [s]
        """
        return ros_helpers.call(self.executor, self.node, srv_type, name, request, timeout)
