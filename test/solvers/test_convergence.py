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
Convergence of both solvers (README, Accuracy).

AB2's order on a smooth friction-free run, the article solver's own convergence,
and the exact solver against the event-driven reference.
"""

import math

from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline.experiments import ACCURACY_EXPERIMENTS
from helpers import constant, run
import numpy as np
import pytest
from reference import Reference

NO_FRICTION = {name: 0.0 for name in CoreXYParams().to_dict() if name.startswith('mu_')}


def _analytic_linear(p, v1, v2, t):
    """Solve M ddq = C dq + B v from rest, constant v: x = (F/c)(t - tm (1 - exp(-t/tm)))."""
    c = 2.0 * p.torque_constant * p.back_emf_constant / (p.pulley_radius * p.motor_resistance)
    g = p.torque_constant / p.motor_resistance
    r = p.pulley_radius
    masses = (p.collar_mass * r + 8 * p.pulley_inertia / r + 2 * p.rotor_inertia / r,
              (p.gantry_mass + p.collar_mass) * r + 4 * p.pulley_inertia / r
              + 2 * p.rotor_inertia / r)
    out = []
    for force, m in zip((g * (v1 + v2), g * (v1 - v2)), masses):
        tm = m / c
        out.append(force / c * (t - tm * (1.0 - np.exp(-t / tm))))
    return out


def test_ab2_is_second_order_without_friction():
    errors = []
    for step in (1e-3, 5e-4, 2.5e-4):
        p = CoreXYParams(time_step=step).replace(**NO_FRICTION)
        r = run(p, constant(3.0, 1.0), 0.5, solver='article')
        x, y = _analytic_linear(p, 3.0, 1.0, r['t'])
        errors.append(max(np.max(np.abs(r['x'] - x)), np.max(np.abs(r['y'] - y))))
    orders = [math.log2(a / b) for a, b in zip(errors[:-1], errors[1:])]
    assert all(1.8 < o < 2.2 for o in orders), (errors, orders)


def test_exact_solver_without_friction_is_first_order():
    # The exact solver's free flight is semi-implicit Euler: first order, checked
    # against the same analytic solution (friction-free, so no modes at all).
    errors = []
    for step in (1e-3, 5e-4, 2.5e-4):
        p = CoreXYParams(time_step=step).replace(**NO_FRICTION)
        r = run(p, constant(3.0, 1.0), 0.5)
        x, y = _analytic_linear(p, 3.0, 1.0, r['t'])
        errors.append(max(np.max(np.abs(r['x'] - x)), np.max(np.abs(r['y'] - y))))
    orders = [math.log2(a / b) for a, b in zip(errors[:-1], errors[1:])]
    assert all(0.9 < o < 1.1 for o in orders), (errors, orders)


def _params(exp, **extra):
    return CoreXYParams(belt_tension_1=exp.belt_tension_1, belt_tension_2=exp.belt_tension_2,
                        **extra)


def _sampled(p, exp, solver, step, dt=0.01):
    r = run(p.replace(time_step=step), exp.signal, exp.duration, solver=solver,
            every=int(round(dt / step)))
    return np.stack([r['x'], r['y']])


@pytest.mark.parametrize('name', ['fig4_rectangular', 'fig5_ramp', 'fig6_circle'])
def test_article_solver_self_convergence(name):
    exp = ACCURACY_EXPERIMENTS[name]
    p = _params(exp)
    runs = {s: _sampled(p, exp, 'article', s) for s in (1e-3, 2.5e-4, 3.125e-5)}
    fine = runs[3.125e-5]
    e1 = np.max(np.abs(runs[1e-3] - fine))
    e4 = np.max(np.abs(runs[2.5e-4] - fine))
    # It converges, though below first order on the circle (its per-axis clamps
    # and the u/w chatter): require a factor 2 between T and T/4.
    assert e4 < e1 / 2.0, (e1, e4)
    assert e1 < 0.05 * max(1.0, np.max(np.abs(fine)))


def _reference(p, exp, dt=0.01):
    ref = Reference(p)
    grid = np.arange(0.0, exp.duration + 0.5 * dt, dt)
    r = ref.simulate(exp.signal, exp.duration, grid, exp.signal.discontinuities(exp.duration))
    return ref, np.stack([r['x'], r['y']])


@pytest.mark.parametrize('name, arm', [('fig4_rectangular', 1.0), ('fig5_ramp', 1.0),
                                       ('fig6_circle', 1.0), ('fig7a_circle', 0.3)])
def test_exact_solver_converges_to_reference(name, arm):
    exp = ACCURACY_EXPERIMENTS[name]
    p = _params(exp, friction_arm=arm)
    ref, q = _reference(p, exp)
    assert ref.events > 0  # the run does switch modes
    # T, T/4, T/16: the circle with the short arm is pre-asymptotic at T = 1 ms.
    errors = [np.max(np.abs(_sampled(p, exp, 'exact', s) - q)) for s in (1e-3, 2.5e-4, 6.25e-5)]
    order = math.log(errors[0] / errors[2]) / math.log(16.0)
    assert 0.7 < order < 1.5, (errors, order)
    assert errors[1] < errors[0] and errors[2] < errors[1]
    assert errors[0] < 1e-2


@pytest.mark.parametrize('name', ['fig7a_circle', 'fig7b_circle'])
def test_fig7_literal_arm_never_moves(name):
    exp = ACCURACY_EXPERIMENTS[name]
    p = _params(exp)
    ref, q = _reference(p, exp)
    # The reference never leaves the holding octagon, and the exact solver stays
    # exactly at the origin.
    assert ref.events == 0 and np.all(q == 0.0)
    assert np.all(_sampled(p, exp, 'exact', 1e-3) == 0.0)
