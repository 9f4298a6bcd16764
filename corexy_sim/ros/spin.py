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
Running an rclpy node as a process: the Jazzy ``main`` form, shared by the executables.

:func:`spin_node` is what ``sim_node`` and ``p_controller`` call from their
``main(args=None)``; :class:`YieldToExecutor` lets a coroutine callback hand
the executor back.  Only this module, ``node`` and ``p_controller`` import rclpy.
"""

import signal
import threading
import time
from typing import Any, Callable, List, Optional, Tuple

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.node import Node


class YieldToExecutor:
    """
    Await this in a coroutine callback to let the executor run other work first.

    rclpy resumes an unfinished task each time its executor wakes; creating a
    no-op task wakes it, so the coroutine goes on right after whatever was
    ready (a cancel request, a command) has been served.

    :param executor: the node's executor (None: nothing to wake, the await just yields)
    """

    def __init__(self, executor: Any):
        self._executor = executor

    def __await__(self):
        if self._executor is not None:
            self._executor.create_task(_noop)
        yield


def _noop() -> None:
    pass


def _shuts_down_within(seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while rclpy.ok():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def _clean_up(node: Optional[Node]) -> None:
    # A second SIGINT often comes while the node is cleaned up: a Ctrl-C in a
    # terminal reaches every process of the group and ros2 launch forwards its
    # own, and rclpy's handler raises KeyboardInterrupt in the main thread for
    # each.  Landing in destroy_node (joining the stepping thread, destroying
    # the publishers) it ended the process with a traceback and the node half
    # destroyed.  The shutdown is under way and the process ends when
    # spin_node returns, so SIGINT stays ignored from here on.
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()


def spin_node(make_node: Callable[[], Node], args: Optional[List[str]] = None,
              start_errors: Tuple[type, ...] = (), name: str = 'spin_node') -> None:
    """
    Run a node in the Jazzy ``main`` form: init, spin until Ctrl-C or shutdown, clean up.

    Called from the main thread, it leaves SIGINT ignored once the spin has
    ended: it is the process's ``main``, and a further Ctrl-C must not break
    the cleanup.

    :param make_node: builds the node (after ``rclpy.init``)
    :param args: the command line (ROS arguments included), or None for ``sys.argv``
    :param start_errors: exceptions that mean a bad start-up value: logged with the
        node's message, then the process exits with status 1
    :param name: the logger of that message when the node could not be built
        (the node's name)
    """
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except start_errors as error:
        get_logger(name if node is None else node.get_name()).fatal(f'cannot start: {error}')
        raise SystemExit(1)
    except RuntimeError:
        # On Ctrl-C rclpy shuts the context down while the executor may still be
        # taking a message (a busy command topic): taking it then fails, sometimes
        # just before the shutdown is visible.  That is the shutdown, not an error;
        # a failure while the context stays up is one.
        try:
            down = _shuts_down_within(1.0)
        except KeyboardInterrupt:
            down = True  # a further Ctrl-C while waiting: the shutdown it is
        if not down:
            raise
    finally:
        _clean_up(node)
