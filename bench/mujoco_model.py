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
The same CoreXY machine in MuJoCo, for the benchmarks (not a product model).

MuJoCo works in forces [N]; the article's Eq. 34 is in torque units [N m]
(every force balance times the pulley radius r).  Dividing Eq. 34 by r:

* mass matrix M / r [kg]: slide joint y carries the gantry and the collar
  (M + m), slide joint x the collar (m); the inertias J / r^2 go on the
  coordinates whose rate turns them: the x joint's armature is the four idlers
  1^1, 1^4, 2^1, 2^4 (4 J' / r^2); each fixed tendon u = x + y and w = x - y has
  the armature of its motor and its two idlers (J / r^2 + 2 J' / r^2).  A tendon
  armature a adds a d d^T to the mass matrix, so the two tendons together add
  2 a on the diagonal and cancel off it: the result is exactly M / r (checked
  by :func:`check_mass_matrix`);
* back-EMF C / r: each motor's current loses Ke omega_k / R, a torque
  Kt Ke omega_k / R, i.e. damping Kt Ke / (R r^2) on each tendon, together
  2 Kt Ke / (R r^2) = -C / r on each axis;
* dry friction b / r: frictionloss c_d / r on joints x, y and tendons u, w
  (the group capacities of :func:`corexy_sim.model.friction.group_capacities`).
  MuJoCo has one friction coefficient per degree of freedom, not a static and
  a kinetic one: pick which with ``friction``.  Its friction is a soft
  constraint; ``noslip_iterations`` > 0 adds the post-solve that makes it hold;
* motor force B v / r: a motor actuator on each tendon with gain Kt / (R r)
  [N / V], controls in volts.
"""

from typing import Optional

from corexy_sim.model.dynamics import mass_diagonal
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np

try:
    import mujoco
except ImportError:  # the benchmarks mark MuJoCo rows "not installed"
    mujoco = None


def available() -> bool:
    """Return whether the ``mujoco`` package can be imported."""
    return mujoco is not None


def mjcf(p: CoreXYParams, friction: str = 'static', noslip_iterations: int = 0,
         integrator: str = 'Euler') -> str:
    """
    Return the MJCF text of the machine.

    :param p: the parameters (travel limits and supply saturation are not modelled)
    :param friction: ``'static'`` or ``'kinetic'`` group capacities as frictionloss
    :param noslip_iterations: MuJoCo's noslip post-solve iterations (0: off)
    :param integrator: MuJoCo integrator name
    """
    r = p.pulley_radius
    caps = group_capacities(p, kinetic=(friction == 'kinetic'))
    fx, fy, fu, fw = (c / r for c in caps)
    arm_x = 4.0 * p.pulley_inertia / r ** 2
    arm_t = p.rotor_inertia / r ** 2 + 2.0 * p.pulley_inertia / r ** 2
    damp_t = p.torque_constant * p.back_emf_constant / (p.motor_resistance * r ** 2)
    gain = p.torque_constant / (p.motor_resistance * r)
    return f"""<mujoco model="corexy">
  <option timestep="{p.time_step!r}" integrator="{integrator}" gravity="0 0 0"
          noslip_iterations="{int(noslip_iterations)}"/>
  <worldbody>
    <body name="gantry">
      <joint name="y" type="slide" axis="0 1 0" frictionloss="{fy!r}"/>
      <inertial pos="0 0 0" mass="{p.gantry_mass!r}" diaginertia="1 1 1"/>
      <body name="collar">
        <joint name="x" type="slide" axis="1 0 0" armature="{arm_x!r}" frictionloss="{fx!r}"/>
        <inertial pos="0 0 0" mass="{p.collar_mass!r}" diaginertia="1 1 1"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="u" armature="{arm_t!r}" damping="{damp_t!r}" frictionloss="{fu!r}">
      <joint joint="x" coef="1"/><joint joint="y" coef="1"/>
    </fixed>
    <fixed name="w" armature="{arm_t!r}" damping="{damp_t!r}" frictionloss="{fw!r}">
      <joint joint="x" coef="1"/><joint joint="y" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="motor_1" tendon="u" gear="{gain!r}"/>
    <motor name="motor_2" tendon="w" gear="{gain!r}"/>
  </actuator>
</mujoco>
"""


def build(p: Optional[CoreXYParams] = None, friction: str = 'static',
          noslip_iterations: int = 0, integrator: str = 'Euler'):
    """Return an ``mujoco.MjModel`` of the machine (see :func:`mjcf`)."""
    if mujoco is None:
        raise ImportError('mujoco is not installed')
    return mujoco.MjModel.from_xml_string(mjcf(p or CoreXYParams(), friction,
                                               noslip_iterations, integrator))


def qpos_index(model):
    """Return the qpos/qvel addresses of joints x and y."""
    jx = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, 'x')
    jy = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, 'y')
    return int(model.jnt_qposadr[jx]), int(model.jnt_qposadr[jy])


def check_mass_matrix(p: Optional[CoreXYParams] = None) -> float:
    """Return the largest relative difference between MuJoCo's mass matrix and M / r."""
    p = p or CoreXYParams()
    model = build(p)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    ix, iy = qpos_index(model)
    mx, my = mass_diagonal(p)
    want = np.zeros((2, 2))
    want[ix, ix], want[iy, iy] = mx / p.pulley_radius, my / p.pulley_radius
    return float(np.max(np.abs(full - want)) / np.max(np.abs(want)))


def simulate(model, voltages, x0: float = 0.0, y0: float = 0.0):
    """
    Step the model from rest with ``mj_step`` and return (x, y, dx, dy) at the end.

    :param voltages: sequence of (v1, v2) [V], one per step
    """
    data = mujoco.MjData(model)
    ix, iy = qpos_index(model)
    data.qpos[ix], data.qpos[iy] = x0, y0
    ctrl = data.ctrl
    for v1, v2 in voltages:
        ctrl[0] = v1
        ctrl[1] = v2
        mujoco.mj_step(model, data)
    return (float(data.qpos[ix]), float(data.qpos[iy]), float(data.qvel[ix]),
            float(data.qvel[iy]))


def verify(quick: bool = False, noslip_iterations: int = 10) -> dict:
    """
    Check the MuJoCo model against corexy_sim's exact solver (Table 1, P = 1 N).

    * mass matrix: MuJoCo's against M / r;
    * steady velocity outside the dead zone (every group sliding, kinetic
      frictionloss): both after 1 s of constant voltages;
    * the dead zone (static frictionloss): position after 1 s at rest under an
      input inside the holding set, without and with noslip, and a breakaway the
      exact holding set predicts but the article's per-axis test does not.

    :returns: plain data for the results file
    """
    from corexy_sim.device import CoreXYDevice
    p = CoreXYParams()
    steps = 200 if quick else 1000
    out = {'mass_matrix_rel_error': check_mass_matrix(p), 'seconds': steps * p.time_step,
           'noslip_iterations': noslip_iterations, 'steady': [], 'hold': []}

    def device_run(v):
        d = CoreXYDevice(p)
        for _ in range(steps):
            d.step(*v)
        return d.x, d.y, d.dx, d.dy

    for v in ((6.0, 0.0), (4.0, 1.0), (-1.0, -5.0)):
        ref = device_run(v)
        mj = simulate(build(p, 'kinetic', noslip_iterations), [v] * steps)
        speed = float(np.hypot(ref[2], ref[3]))
        out['steady'].append({
            'v': list(v), 'corexy_velocity': [ref[2], ref[3]], 'mujoco_velocity': [mj[2], mj[3]],
            'rel_error': float(np.hypot(mj[2] - ref[2], mj[3] - ref[3]) / speed)})
    for v, what in (((1.2, 0.3), 'inside the holding set'),
                    ((0.5, -0.8), 'inside the holding set'),
                    ((1.8, 0.45), 'outside the octagon, inside the article rectangle')):
        ref = device_run(v)
        row = {'v': list(v), 'what': what, 'corexy_displacement': float(np.hypot(ref[0], ref[1]))}
        for ns in (0, noslip_iterations):
            mj = simulate(build(p, 'static', ns), [v] * steps)
            row[f'mujoco_displacement_noslip_{ns}'] = float(np.hypot(mj[0], mj[1]))
        out['hold'].append(row)
    return out
