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
Draw the figures of the README's ros2_control section.

``docs/figures/control_diagram.png``
    the URDF / TF tree on the machine seen from above and the data flow between
    sim_node and the ros2_control stack (drawn with matplotlib: RViz is not
    available on the machine the README was made on).
``docs/figures/control_tracking.png``
    the collar's tracking error during joint_trajectory_controller goals run
    through the real stack (``bench/control_stack.py track`` records the CSV),
    against the band in which the proportional term alone cannot break the
    dead zone.

Run from the package root: ``python3 docs/readme/make_control.py`` (needs
matplotlib and pyyaml; reads config/controllers.yaml for the gains).
"""

import ast
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIGURES = os.path.join(ROOT, 'docs', 'figures')
sys.path.insert(0, ROOT)

import matplotlib  # noqa: E402, I100
matplotlib.use('Agg')
from matplotlib.patches import Circle, FancyArrowPatch, FancyBboxPatch, Rectangle  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402


def _box(ax, x, y, w, h, text, color='#dde8f5', size=8.5):
    ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle='round,pad=0.02', fc=color, ec='#335',
                                lw=1.0))
    ax.text(x + w / 2, y + h / 2, text, ha='center', va='center', fontsize=size)


def _arrow(ax, start, end, text='', offset=(0.0, 0.0), both=False, size=7.5):
    ax.add_patch(FancyArrowPatch(start, end, arrowstyle='<|-|>' if both else '-|>',
                                 mutation_scale=10, lw=1.0, color='#333'))
    if text:
        ax.text((start[0] + end[0]) / 2 + offset[0], (start[1] + end[1]) / 2 + offset[1], text,
                ha='center', va='center', fontsize=size,
                bbox={'fc': 'white', 'ec': 'none', 'pad': 0.5})


def diagram(path):
    """Draw the machine's frames and the stack's data flow."""
    fig, (top, flow) = plt.subplots(1, 2, figsize=(13, 5.6),
                                    gridspec_kw={'width_ratios': [1, 1.55]})
    # -- the machine from above, URDF frames -----------------------------------------
    h, m = 0.25, 0.04
    top.add_patch(Rectangle((-h - m, -h - m), 2 * (h + m), 2 * (h + m), fill=False,
                            ec='#999', lw=6))
    x, y = 0.1, 0.06
    top.add_patch(Rectangle((-h - m, y - 0.01), 2 * (h + m), 0.02, fc='#555'))
    top.add_patch(Rectangle((x - 0.015, y - 0.015), 0.03, 0.03, fc='#2a2'))
    for px, color, name in ((-h - m, '#d22', 'motor_1'), (h + m, '#22d', 'motor_2')):
        top.add_patch(Circle((px, h + m), 0.05, fc=color, alpha=0.8))
        top.text(px, h + m + 0.075, f'{name}_pulley\n(revolute {name}, z)', ha='center',
                 fontsize=8)
    for (ox, oy), label in (((0.0, 0.0), 'base_link'), ((0.0, y), 'gantry'),
                            ((x, y), 'collar')):
        top.annotate('', (ox + 0.06, oy), (ox, oy),
                     arrowprops={'arrowstyle': '-|>', 'color': 'r', 'lw': 1.2})
        top.annotate('', (ox, oy + 0.06), (ox, oy),
                     arrowprops={'arrowstyle': '-|>', 'color': 'g', 'lw': 1.2})
        top.text(ox + 0.005, oy - 0.03, label, fontsize=8.5, weight='bold')
    dashed = {'arrowstyle': '-|>', 'color': 'k', 'lw': 1.5, 'ls': '--'}
    top.annotate('', (0.0, y), (0.0, 0.0), arrowprops=dashed)
    top.text(-0.17, y / 2, 'gantry_y\n(prismatic y)', fontsize=8, va='center')
    top.annotate('', (x, y + 0.045), (0.0, y + 0.045),
                 arrowprops=dashed)
    top.text(x / 2, y + 0.07, 'collar_x (prismatic x)', fontsize=8, ha='center')
    top.text(0.0, -h - m - 0.07, 'x = r (theta_1 + theta_2) / 2,  y = r (theta_1 - theta_2) / 2'
             '\n(not a URDF mimic: sim_node publishes all four joints)', ha='center',
             fontsize=8)
    top.set_xlim(-0.38, 0.38)
    top.set_ylim(-0.4, 0.42)
    top.set_aspect('equal')
    top.axis('off')
    top.set_title('urdf/corexy.urdf.xacro from above: links, joints, TF frames', fontsize=10)
    # -- the data flow -------------------------------------------------------------------
    ax = flow
    _box(ax, 0.0, 0.38, 0.22, 0.24, 'sim_node\n(corexy_sim)\n1 kHz steps', '#f5e6c8', 9)
    _box(ax, 0.36, 0.30, 0.30, 0.40, 'ros2_control_node\n(controller_manager, 250 Hz)\n\n'
         'corexy_motors:\nJointStateTopicSystem\n(motor_1, motor_2)\n\ncorexy_axes:\n'
         'JointStateTopicSystem\n(gantry_y, collar_x)', '#dde8f5', 8)
    _box(ax, 0.78, 0.74, 0.22, 0.13, 'joint_state_broadcaster', '#e3f0dd')
    _box(ax, 0.78, 0.46, 0.22, 0.13, 'effort_controller\n(JointGroupEffort)', '#e3f0dd')
    _box(ax, 0.78, 0.18, 0.22, 0.13, 'joint_trajectory_\ncontroller (PID, effort)', '#e3f0dd')
    _box(ax, 0.36, 0.86, 0.30, 0.11, 'robot_state_publisher\n(URDF -> robot_description, /tf)',
         '#eee')
    _arrow(ax, (0.22, 0.56), (0.36, 0.56), 'sim/joint_states\nJointState 1 kHz\n(4 joints)',
           (0.0, 0.07))
    _arrow(ax, (0.36, 0.44), (0.22, 0.44), 'sim/joint_commands\nJointState 250 Hz\n'
           'effort = V', (0.0, -0.075))
    _arrow(ax, (0.66, 0.62), (0.78, 0.80), '')
    _arrow(ax, (0.78, 0.52), (0.66, 0.52), '')
    _arrow(ax, (0.78, 0.24), (0.66, 0.40), '')
    _arrow(ax, (0.89, 0.87), (0.66, 0.93), 'joint_states', (0.03, 0.02))
    _arrow(ax, (0.44, 0.86), (0.44, 0.70), 'robot_description', (-0.085, 0.0))
    ax.text(0.89, 0.40, 'effort_controller/commands\nFloat64MultiArray [v1, v2]', ha='center',
            fontsize=7.5)
    ax.text(0.89, 0.12, 'follow_joint_trajectory\n(FollowJointTrajectory action)',
            ha='center', fontsize=7.5)
    ax.text(0.11, 0.28, 'also: collar/pose, collar/twist,\nmotor_currents, dead_zone, markers,'
            '\n/diagnostics; motor_voltages in', ha='center', fontsize=7.5)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(0.05, 1.0)
    ax.axis('off')
    ax.set_title('launch/control.launch.py: data flow', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _header(path):
    with open(path) as f:
        first = f.readline()
    goals = ast.literal_eval(first.split('error_code): ', 1)[1].split('; voltage', 1)[0])
    bounds = {}
    for key in ('voltage_bound_sum', 'voltage_bound_diff'):
        bounds[key] = float(first.split(key + ' ', 1)[1].split(' V', 1)[0])
    return goals, bounds


def tracking(csv_path, path):
    """Plot the collar-space tracking error of the recorded goals against the P-only band."""
    goals, bounds = _header(csv_path)
    data = np.genfromtxt(csv_path, delimiter=',', names=True, skip_header=1)
    with open(os.path.join(ROOT, 'config', 'controllers.yaml')) as f:
        jtc = yaml.safe_load(f)['/**/joint_trajectory_controller']['ros__parameters']
    kp = jtc['gains']['motor_1']['p']
    tolerance = jtc['constraints']['motor_1']['goal']
    r = 0.05
    t = data['t'] - data['t'][0]
    # The error against the trajectory while it runs, against the goal after its end
    # (JTC then holds wherever the joints are and reports 0).
    after = data['t'] > data['goal_end']
    err_1 = np.where(after, data['goal_1'] - data['pos_1'], data['err_1'])
    err_2 = np.where(after, data['goal_2'] - data['pos_2'], data['err_2'])
    # theta = (x +- y) / r inverted: the error in collar coordinates [mm].
    e_x = 1e3 * r * (err_1 + err_2) / 2.0
    e_y = 1e3 * r * (err_1 - err_2) / 2.0
    # At rest with the output kp e only, the collar stays stuck while |v1 + v2| and
    # |v1 - v2| are inside the article's dead-zone box (Eq. 58): |e_x| < r Vs / (2 kp).
    band_x = 1e3 * r * bounds['voltage_bound_sum'] / (2.0 * kp)
    band_y = 1e3 * r * bounds['voltage_bound_diff'] / (2.0 * kp)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, e, band, name in ((axes[0], e_x, band_x, 'x'), (axes[1], e_y, band_y, 'y')):
        ax.axhspan(-band, band, color='#f4c7c3', alpha=0.6,
                   label=f'P-only dead-zone band +-{band:.2f} mm (kp = {kp:g} V/rad)')
        ax.plot(t, e, lw=1.0, color='#124',
                label=f'error {name}: reference (goal after its end) - collar')
        ax.axhline(1e3 * r * tolerance, color='#888', ls=':', lw=1.0,
                   label=f'goal tolerance (one motor at {tolerance} rad)')
        ax.axhline(-1e3 * r * tolerance, color='#888', ls=':', lw=1.0)
        ax.set_ylabel(f'e_{name} [mm]')
        ax.legend(fontsize=7.5, loc='upper right')
        ax.grid(alpha=0.3)
    axes[2].plot(t, data['u_1'], lw=0.8, label='u_1 (motor_1 effort command)')
    axes[2].plot(t, data['u_2'], lw=0.8, label='u_2')
    axes[2].set_ylabel('voltage [V]')
    axes[2].set_xlabel('time [s] (controller_state stamps)')
    axes[2].legend(fontsize=7.5, loc='upper right')
    axes[2].grid(alpha=0.3)
    moves = ', '.join(f'({1e3 * dx:g}, {1e3 * dy:g}) mm' for dx, dy, _ in goals)
    axes[0].set_title(f'joint_trajectory_controller through the stack: moves {moves}',
                      fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return {'band_x_mm': band_x, 'band_y_mm': band_y, 'goals': goals,
            'final_error_mm': (float(e_x[-1]), float(e_y[-1]))}


def main():
    """Draw both figures (the tracking plot when its CSV exists)."""
    diagram(os.path.join(FIGURES, 'control_diagram.png'))
    print('docs/figures/control_diagram.png')
    csv_path = os.path.join(FIGURES, 'control_tracking.csv')
    if os.path.exists(csv_path):
        print(tracking(csv_path, os.path.join(FIGURES, 'control_tracking.png')))


if __name__ == '__main__':
    main()
