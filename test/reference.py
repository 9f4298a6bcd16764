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
High-accuracy reference for the exact solver: event-driven integration (test code only).

The physics is the exact solver's (README, 'The model in a paragraph'): Eq. 34 in torque units,

    M ddq = C dq + B v + sum_d f_d d,      d in {x=(1,0), y=(0,1), u=(1,1), w=(1,-1)},

where f_d is the friction of group d.  A group whose rate d . dq is nonzero gives
kinetic friction f_d = -k_d sign(d . dq); a group at rest gives whatever force in
[-c_d, c_d] keeps it at rest (c_d static, k_d kinetic capacities from
:func:`corexy_sim.model.friction.group_capacities`).  Between events the motion is in one
of three modes:

* ``slide``: every rate nonzero, a smooth ODE with fixed friction signs sigma;
* ``line``: one group d at rest, the collar moving along the line d . dq = 0; the
  group's force lambda d is the one that keeps d . ddq = 0, valid while
  |lambda| <= c_d;
* ``stuck``: dq = 0, valid while B v stays in the holding octagon
  {sum_d lambda_d d : |lambda_d| <= c_d}.

``scipy.integrate.solve_ivp`` integrates each mode with tight tolerances and stops
at events: a rate reaching zero (slide), the collar stopping or the group's force
reaching c_d (line), B v leaving the octagon (stuck).  At each event and at each
input discontinuity the next mode is chosen from the state:

* a group whose rate reaches zero sticks if static friction holds it
  (|lambda| <= c_d), otherwise it passes through zero, the friction reversing;
* from rest, the initial acceleration is the maximal-dissipation one (the
  continuous-time limit of the exact solver's minimization): a minimizes
  1/2 (a - M^-1 F)^T M (a - M^-1 F) + sum_d c_d |d . a|; its position (origin, a
  line or a sector) names the mode.  Once moving, a group's friction drops to
  kinetic; if with kinetic friction the chosen sector is not consistent (a
  group's rate would turn straight back), that group sticks instead, and a
  sticking group whose force then exceeds c_d breaks away.

Nothing here calls the solvers under test; only the parameter set and the group
capacities (checked against the article's normal forces in the tests) are shared.
"""

import math
from typing import Callable, List, Optional, Sequence, Tuple

from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np
from scipy.integrate import solve_ivp

#: The four friction directions, in group_capacities order (x, y, u, w).
DIRECTIONS = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]])
#: A direction along each group's line d . z = 0.
LINE_DIRECTIONS = np.array([[0.0, 1.0], [1.0, 0.0], [1.0, -1.0], [1.0, 1.0]])

#: Below this speed [m/s] a velocity at an event is taken as exactly rest.
REST_SPEED = 1e-10


def _sign(value: float) -> int:
    value = float(value)
    return (value > 0.0) - (value < 0.0)


class Reference:
    """
    Event-driven integrator of the exact solver's physics.

    :param params: the parameter set (travel limits and supply saturation are not
        modelled; keep them disabled or out of reach)
    :param rtol: solve_ivp relative tolerance
    :param atol: solve_ivp absolute tolerance
    :param max_step: largest solver step [s] (also the resolution at which the
        octagon-exit events are searched for while stuck under smooth inputs)
    """

    def __init__(self, params: CoreXYParams, rtol: float = 1e-10, atol: float = 1e-12,
                 max_step: float = 2e-3):
        p = params
        r = p.pulley_radius
        # Eq. 36, written out here rather than taken from the code under test.
        self.m = np.array([p.collar_mass * r + 8.0 * p.pulley_inertia / r
                           + 2.0 * p.rotor_inertia / r,
                           (p.gantry_mass + p.collar_mass) * r + 4.0 * p.pulley_inertia / r
                           + 2.0 * p.rotor_inertia / r])
        # Eq. 37 (negative) and Eq. 38.
        self.c = -2.0 * p.torque_constant * p.back_emf_constant / (r * p.motor_resistance)
        self.gain = p.torque_constant / p.motor_resistance
        self.cs = np.array(group_capacities(p))
        self.ck = np.array(group_capacities(p, kinetic=True))
        self.rtol, self.atol, self.max_step = rtol, atol, max_step
        #: Number of mode switches in the last run (diagnostics).
        self.events = 0
        self._piece, self._edge = (-math.inf, math.inf), 0.0

    # -- forces ----------------------------------------------------------------------

    def force(self, signal: Callable[[float], Tuple[float, float]], t: float) -> np.ndarray:
        """
        Return B v(t) [N m] (Eq. 50), v read inside the current input piece.

        Between two discontinuities the input is smooth, but a piecewise input
        evaluated in floating point may switch a hair before the nominal jump
        time; reading it no closer than ``_edge`` to the piece's ends keeps each
        piece on its own value.
        """
        a, b = self._piece
        v1, v2 = signal(min(max(t, a + self._edge), b - self._edge))
        return self.gain * np.array([v1 + v2, v1 - v2])

    def _kinetic(self, sigma: Sequence[int]) -> np.ndarray:
        # Kinetic friction of the sliding groups (sigma_d != 0), against their rates.
        return -(self.ck * np.asarray(sigma, dtype=float)) @ DIRECTIONS

    def line_force(self, d: int, sigma: Sequence[int], dq: np.ndarray,
                   force: np.ndarray) -> Tuple[float, np.ndarray]:
        """
        Return (lambda, ddq) for group d held at rest, the others sliding with signs sigma.

        lambda [N m] is the group's friction (lambda * d is its generalized force),
        chosen so that d . ddq = 0.
        """
        g = self.c * dq + force + self._kinetic(sigma)
        dd = DIRECTIONS[d]
        lam = -float(dd @ (g / self.m)) / float(dd @ (dd / self.m))
        return lam, (g + lam * dd) / self.m

    def in_octagon(self, force: np.ndarray) -> bool:
        """Test whether static friction can hold the push ``force`` at rest."""
        return max(self._facets(force)) <= 0.0

    def _facets(self, force: np.ndarray) -> List[float]:
        # The zonotope's facets are perpendicular to its generators: for the normal
        # n_d of each direction, |n_d . F| <= sum_e c_e |n_d . e|.
        out = []
        for line in LINE_DIRECTIONS:
            n = line  # perpendicular to the group whose line it spans
            support = float(np.sum(self.cs * np.abs(DIRECTIONS @ n)))
            out.append(abs(float(n @ force)) - support)
        return out

    # -- mode choice -----------------------------------------------------------------

    def _initial_acceleration(self, force: np.ndarray) -> np.ndarray:
        """
        Return the maximal-dissipation acceleration from rest under ``force``.

        a minimizes J(a) = 1/2 (a - a0)^T M (a - a0) + sum_d c_d |d . a| with
        a0 = M^-1 F (static capacities).  Candidates: the origin, the soft-threshold
        minimizer on each line d . a = 0 and the stationary point of each sector.
        """
        a0 = force / self.m

        def cost(a):
            e = a - a0
            return 0.5 * float(e @ (self.m * e)) + float(self.cs @ np.abs(DIRECTIONS @ a))

        best, best_cost = np.zeros(2), cost(np.zeros(2))
        for d in range(4):
            e = LINE_DIRECTIONS[d]
            k = float(np.sum(self.cs * np.abs(DIRECTIONS @ e)))  # the others' |d' . e|
            p = float(e @ force)
            s = _sign(p) * max(abs(p) - k, 0.0) / float(e @ (self.m * e))
            cand = s * e
            if cost(cand) < best_cost:
                best, best_cost = cand, cost(cand)
        for sx in (-1, 1):
            for sy in (-1, 1):
                for su in (-1, 1):
                    for sw in (-1, 1):
                        sigma = np.array([sx, sy, su, sw], dtype=float)
                        cand = a0 - (self.cs * sigma) @ DIRECTIONS / self.m
                        if np.all(sigma * (DIRECTIONS @ cand) > 0.0) and cost(cand) < best_cost:
                            best, best_cost = cand, cost(cand)
        return best

    def _mode_from_rest(self, force: np.ndarray):
        if self.in_octagon(force):
            return ('stuck',)
        a = self._initial_acceleration(force)
        rates = DIRECTIONS @ a
        scale = float(np.max(np.abs(rates)))
        zero = [d for d in range(4) if abs(rates[d]) <= 1e-12 * scale]
        sigma = [0 if d in zero else _sign(rates[d]) for d in range(4)]
        if len(zero) == 1:
            mode = ('line', zero[0], tuple(sigma))
        elif not zero:
            mode = ('slide', tuple(sigma))
        else:
            raise RuntimeError(f'degenerate breakaway direction {a} under push {force}')
        # Friction drops to kinetic once moving: settle on a consistent mode.
        dq = np.zeros(2)
        for _ in range(6):
            if mode[0] == 'line':
                _, d, sig = mode
                lam, acc = self.line_force(d, sig, dq, force)
                if abs(lam) > self.cs[d]:
                    sig = list(sig)
                    sig[d] = -_sign(lam)
                    mode = ('slide', tuple(sig))
                    continue
                j = next(i for i in range(4) if sig[i] != 0)
                if _sign(float(DIRECTIONS[j] @ acc)) != sig[j]:
                    raise RuntimeError(f'inconsistent line mode {mode} under push {force}')
                return mode
            sig = mode[1]
            acc = (force + self._kinetic(sig)) / self.m
            bad = [d for d in range(4) if sig[d] * float(DIRECTIONS[d] @ acc) <= 0.0]
            if not bad:
                return mode
            sig = list(sig)
            sig[bad[0]] = 0
            mode = ('line', bad[0], tuple(sig))
        raise RuntimeError(f'no consistent breakaway mode under push {force}')

    def _mode_moving(self, dq: np.ndarray, force: np.ndarray, zero: Optional[int],
                     breakaway: bool):
        """Choose the mode of a moving collar; ``zero`` is a group whose rate is 0."""
        rates = DIRECTIONS @ dq
        sigma = [_sign(r) for r in rates]
        if zero is None:
            return ('slide', tuple(sigma))
        sigma[zero] = 0
        lam, _ = self.line_force(zero, sigma, dq, force)
        if abs(lam) <= self.cs[zero] and not breakaway:
            return ('line', zero, tuple(sigma))
        sigma[zero] = -_sign(lam)
        return ('slide', tuple(sigma))

    # -- integration -----------------------------------------------------------------

    def _rhs(self, mode, signal):
        if mode[0] == 'slide':
            fric = self._kinetic(mode[1])

            def rhs(t, s):
                dq = s[2:]
                return np.concatenate([dq, (self.c * dq + self.force(signal, t) + fric) / self.m])
        elif mode[0] == 'line':
            _, d, sig = mode

            def rhs(t, s):
                dq = s[2:]
                _, acc = self.line_force(d, sig, dq, self.force(signal, t))
                return np.concatenate([dq, acc])
        else:
            def rhs(t, s):
                return np.zeros(4)
        return rhs

    def _events(self, mode, signal):
        events = []
        if mode[0] == 'slide':
            for d in range(4):
                def ev(t, s, d=d):
                    return float(DIRECTIONS[d] @ s[2:])
                ev.terminal, ev.direction = True, -mode[1][d]
                ev.kind = ('zero', d)
                events.append(ev)
        elif mode[0] == 'line':
            _, d, sig = mode
            j = next(i for i in range(4) if sig[i] != 0)

            def stop(t, s):
                return float(DIRECTIONS[j] @ s[2:])
            stop.terminal, stop.direction, stop.kind = True, -sig[j], ('stop', d)

            def slip(t, s):
                lam, _ = self.line_force(d, sig, s[2:], self.force(signal, t))
                return abs(lam) - self.cs[d]
            slip.terminal, slip.direction, slip.kind = True, 1, ('slip', d)
            events += [stop, slip]
        else:
            for k in range(4):
                def leave(t, s, k=k):
                    return self._facets(self.force(signal, t))[k]
                leave.terminal, leave.direction, leave.kind = True, 1, ('leave', k)
                events.append(leave)
        return events

    def simulate(self, signal, t_end: float, t_grid: np.ndarray,
                 discontinuities: Sequence[float] = (), x0: float = 0.0,
                 y0: float = 0.0) -> dict:
        """
        Integrate from rest at (x0, y0) to t_end and sample on t_grid.

        :param signal: t [s] -> (v1, v2) [V]; right-continuous
        :param t_end: end time [s]
        :param t_grid: sample times [s] within [0, t_end]
        :param discontinuities: times where the input jumps; integration restarts there
        :returns: dict of arrays ``t, x, y, dx, dy`` on t_grid
        """
        t_grid = np.asarray(t_grid, dtype=float)
        out = np.full((4, t_grid.size), np.nan)
        state = np.array([x0, y0, 0.0, 0.0])
        cuts = [0.0] + [t for t in sorted(discontinuities) if 0.0 < t < t_end] + [t_end]
        self.events = 0
        for a, b in zip(cuts[:-1], cuts[1:]):
            self._piece, self._edge = (a, b), 1e-7 * (b - a)
            t = a
            zero, breakaway = None, False
            stalls = 0
            while t < b:
                mode = self._decide(state, signal, t, zero, breakaway)
                sol = solve_ivp(self._rhs(mode, signal), (t, b), state, method='DOP853',
                                rtol=self.rtol, atol=self.atol, max_step=self.max_step,
                                events=self._events(mode, signal), dense_output=True)
                if sol.status < 0:
                    raise RuntimeError(sol.message)
                t_stop = float(sol.t[-1])
                mask = (t_grid >= t) & (t_grid <= t_stop)
                if np.any(mask):
                    out[:, mask] = sol.sol(t_grid[mask])
                state = sol.y[:, -1].copy()
                zero, breakaway = None, False
                if sol.status == 1:
                    self.events += 1
                    fired = [i for i, te in enumerate(sol.t_events) if te.size]
                    kind = self._events(mode, signal)[fired[0]].kind
                    if kind[0] == 'zero':
                        zero = kind[1]
                    elif kind[0] == 'slip':
                        zero, breakaway = kind[1], True
                    elif kind[0] == 'stop':
                        state[2:] = 0.0
                    elif kind[0] == 'leave':
                        # The root is within rounding of the octagon's edge: step past it
                        # (by at most 1 us, a negligible rest) so the push is outside.
                        dt = 1e-13
                        while self.in_octagon(self.force(signal, t_stop)) and dt < 1e-6:
                            t_stop = min(t_stop + dt, b)
                            dt *= 2.0
                stalls = stalls + 1 if t_stop <= t else 0
                if stalls > 20:
                    raise RuntimeError(f'mode switching stalls at t = {t!r} in mode {mode}')
                t = t_stop
                if mode[0] == 'stuck':
                    state[2:] = 0.0
        return {'t': t_grid, 'x': out[0], 'y': out[1], 'dx': out[2], 'dy': out[3]}

    def _decide(self, state, signal, t, zero, breakaway):
        dq = state[2:]
        force = self.force(signal, t)
        if math.hypot(dq[0], dq[1]) <= REST_SPEED:
            state[2:] = 0.0
            return self._mode_from_rest(force)
        if zero is None:
            # A restart (input jump) while moving: a group may be on its line already.
            rates = DIRECTIONS @ dq
            speed = math.hypot(dq[0], dq[1])
            on_line = [d for d in range(4) if abs(rates[d]) <= 1e-9 * speed]
            zero = on_line[0] if on_line else None
        if zero is not None:
            # Put the group exactly on its line (the event root is within rtol of it).
            dd = DIRECTIONS[zero]
            dq -= (dd @ dq) / (dd @ dd) * dd
            state[2:] = dq
        return self._mode_moving(dq, force, zero, breakaway)
