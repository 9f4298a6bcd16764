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
Spinning helpers shared by the ROS tests (in-process and launch_testing).

They take an rclpy executor and never import rclpy themselves, so this module
imports anywhere; the tests that use it skip without ROS.  launch_test loads a
test file without putting its folder on ``sys.path``; those files add it first.
"""

import time
from typing import Any, Callable


def wait_for(executor: Any, predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
    """
    Spin ``executor`` until ``predicate()`` holds or ``timeout`` [s] passes; return it.

    :param executor: an rclpy executor with the test's nodes
    :param predicate: checked before every spin of at most 10 ms
    :param timeout: wall-clock limit [s]
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def spin_for(executor: Any, seconds: float) -> None:
    """
    Spin ``executor`` for ``seconds`` [s] of wall-clock time.

    :param executor: an rclpy executor with the test's nodes
    :param seconds: how long [s]
    """
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def call(executor: Any, node: Any, srv_type: Any, name: str, request: Any,
         timeout: float = 10.0) -> Any:
    """
    Call a service from ``node`` and spin until the response; return it.

    :param executor: an rclpy executor spinning ``node`` (and the server, in-process)
    :param node: the client's node
    :param srv_type: the service type, e.g. ``std_srvs.srv.Trigger``
    :param name: the service name
    :param request: the request message
    :param timeout: wall-clock limit [s] for the server to appear and to answer
    :raises AssertionError: if the service does not appear or answer in time
    """
    client = node.create_client(srv_type, name)
    try:
        assert wait_for(executor, client.service_is_ready, timeout), f'no service {name}'
        future = client.call_async(request)
        assert wait_for(executor, future.done, timeout), f'no response from {name}'
        return future.result()
    finally:
        node.destroy_client(client)
