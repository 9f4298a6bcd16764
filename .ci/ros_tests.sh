#!/usr/bin/env bash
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

# The ROS 2 tests of corexy_sim: build the package with colcon into a temporary
# workspace, source it, run the rclpy node tests and the launch_testing tests (the
# node alone, and the whole ros2_control stack where its packages are installed).
# Exits non-zero on any failure.  Works on a fresh clone.
#
# Environment:
#   ROS_SETUP      ROS 2 setup file (default /opt/ros/jazzy/setup.bash)
#   ROS_TEST_PY    python with pytest < 9 for launch_testing's plugin
#                  (default /opt/ros/jazzy_pytest_venv/bin/python, else python3)
#   ROS_DOMAIN_ID  default 77; discovery is limited to localhost
#   KEEP_WS=1      keep the temporary workspace

set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ros_setup="${ROS_SETUP:-/opt/ros/jazzy/setup.bash}"
if [[ ! -f "$ros_setup" ]]; then
  echo "ros_tests: $ros_setup not found; nothing to do" >&2
  exit 0
fi

py="${ROS_TEST_PY:-/opt/ros/jazzy_pytest_venv/bin/python}"
[[ -x "$py" ]] || py="$(command -v python3)"

ws="$(mktemp -d "${TMPDIR:-/tmp}/corexy_sim_ws.XXXXXX")"
cleanup() { [[ "${KEEP_WS:-0}" == 1 ]] || rm -rf "$ws"; }
trap cleanup EXIT

# setup.bash reads unset variables; relax -u while sourcing.
set +u
# shellcheck disable=SC1090
source "$ros_setup"
set -u
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-77}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PYTHONUNBUFFERED=1

# colcon as a command where it is one, else as the module of the python that has it
# (a pyenv python's console scripts may lack a shim).
if command -v colcon > /dev/null; then colcon=(colcon); else colcon=(python3 -m colcon); fi
# missing_packages NAME...: print the ROS packages among NAME... that are not installed
# (nothing when all are), or "(ament_index_python failed)".
missing_packages() {
  "$py" - "$@" <<'PY' || echo "(ament_index_python failed)"
import sys
from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
missing = []
for name in sys.argv[1:]:
    try:
        get_package_share_directory(name)
    except PackageNotFoundError:
        missing.append(name)
print(' '.join(missing))
PY
}

# corexy_sim and, where the ros2_control headers are installed, its hardware component
# (hardware/: colcon does not look inside a package's folder, so it is named here).
packages=(corexy_sim)
paths=("$repo")
if [[ -z "$(missing_packages hardware_interface)" ]]; then
  packages+=(corexy_sim_hardware)
  paths+=("$repo/hardware")
fi
echo "ros_tests: building ${packages[*]} from $repo in $ws"
(cd "$ws" && "${colcon[@]}" build --packages-select "${packages[@]}" --base-paths "${paths[@]}" \
   --build-base "$ws/build" --install-base "$ws/install" \
   --event-handlers console_direct-) > "$ws/build.log" 2>&1 || {
  cat "$ws/build.log"; echo "ros_tests: colcon build failed" >&2; exit 1; }
set +u
# shellcheck disable=SC1091
source "$ws/install/local_setup.bash"
set -u

# Run from the workspace, not the repository, so that the installed package
# (with its config, launch file and console script) is the one under test.
cd "$ws"
status=0
"$py" -m pytest -q -rs -p no:cacheprovider "$repo/test/ros/test_sim_node.py" \
  "$repo/test/ros/test_launch_files.py" "$repo/test/ros/test_security.py" \
  "$repo/test/ros/test_description.py" "$repo/test/ros/test_control_launch_file.py" \
  "$repo/test/ros/test_params_file.py" "$repo/test/ros/test_codecs_rclpy.py" \
  "$repo/test/ros/test_launch_arguments.py" || status=1
# A bag written offline, read by rosbag2_py and deserialized by rclpy (issue 15: the
# shipped Jazzy definitions).
"$py" -m pytest -q -rs -p no:cacheprovider "$repo/test/ros/test_offline_bag_rclpy.py" || status=1
# No file left in the temp dir after a launch (sim, and control and record where their
# packages are installed: the test skips them with the reason otherwise).
"$py" -m pytest -q -rs -p no:cacheprovider "$repo/test/ros/test_launch_temp_files.py" || status=1
# The identification workflow (issue 17): sim_node with a params file of its own, the
# excitation played with ros2 bag play, ros2 bag record, corexy-sim identify, the fitted twin.
"$py" -m pytest -q -rs -p no:cacheprovider "$repo/test/ros/test_identify_workflow.py" || status=1
for launch_file in test_sim_node_launch.py test_namespace_launch.py test_respawn_launch.py; do
  if command -v launch_test > /dev/null; then
    launch_test "$repo/test/ros/$launch_file" || status=1
  else
    "$py" -m pytest -q -p no:cacheprovider "$repo/test/ros/$launch_file" || status=1
  fi
done
# test_description.py (above): the URDF expanded with the ROS xacro, and the JointState
# protocol against it.  The whole ros2_control stack of control.launch.py, where its packages are installed.
missing="$(missing_packages controller_manager joint_state_broadcaster effort_controllers \
  joint_trajectory_controller joint_state_topic_hardware_interface robot_state_publisher \
  xacro tf2_ros_py control_msgs)"
# test_fleet_launch.py: two stacks in one graph (frame_prefix and namespaced TF), and
# record.launch.py's bag of one of them counted against the node's step count (needs ros2 bag, mcap).
if [[ -z "$missing" ]]; then
  missing_bag="$(missing_packages ros2bag rosbag2_py rosbag2_storage_mcap)"
fi
for launch_file in test_control_launch.py test_fleet_launch.py; do
  why="$missing"
  [[ -z "$why" && "$launch_file" == test_fleet_launch.py ]] && why="${missing_bag:-}"
  if [[ -n "$why" ]]; then
    echo "ros_tests: SKIPPED test/ros/$launch_file: not installed: $why"
  elif command -v launch_test > /dev/null; then
    launch_test "$repo/test/ros/$launch_file" || status=1
  else
    "$py" -m pytest -q -p no:cacheprovider "$repo/test/ros/$launch_file" || status=1
  fi
done
# The stack under stress-ng load (60 s) and a 5 kHz flood of bogus commands (20 s),
# then ros2_control_node killed: the short version of bench/control_stack.py measure.
if [[ -z "$missing" ]]; then
  "$py" -m pytest -q -rs -s -p no:cacheprovider "$repo/test/ros/test_control_load.py" || status=1
fi
# The ament linters, as `colcon test` runs them (from the package's source folder).
(cd "$repo" && "$py" -m pytest -q -p no:cacheprovider test/test_flake8.py test/test_pep257.py \
   test/test_copyright.py) || status=1
# The C++ component's ament linters (uncrustify and cppcheck are not in this installation).
if [[ " ${packages[*]} " == *" corexy_sim_hardware "* ]]; then
  (cd "$repo/hardware" && ament_cpplint src && ament_lint_cmake CMakeLists.txt \
     && ament_xmllint package.xml corexy_sim_hardware.xml && ament_copyright src CMakeLists.txt) \
     > "$ws/hardware_lint.log" 2>&1 || { cat "$ws/hardware_lint.log"; status=1; }
fi
# A bag written offline by `corexy-sim run --bag` (see .ci/run) must open with ros2 bag.
if [[ -n "${BAG_TO_CHECK:-}" ]]; then
  info="$(ros2 bag info "$BAG_TO_CHECK" 2>&1)" || { echo "$info"; status=1; }
  # The per-step topics, from the one table (corexy_sim/ros/topics.py).
  bag_topics="$("$py" -m corexy_sim.ros.topics --bag-topics)" || status=1
  [[ -n "$bag_topics" ]] || { echo "ros_tests: no topic list from corexy_sim.ros.topics"; status=1; }
  for topic in $bag_topics; do
    grep -q "Topic: $topic |" <<< "$info" || { echo "ros2 bag info: $topic missing"; status=1; }
  done
  echo "ros_tests: ros2 bag info read $BAG_TO_CHECK"
fi
[[ $status == 0 ]] && echo "ros_tests: all passed" || echo "ros_tests: FAILED" >&2
exit $status
