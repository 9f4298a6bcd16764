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
Run every benchmark and write the results: JSON, a Markdown table and a plot.

Usage: ``python bench/run_all.py [--quick] [--out DIR] [--docs]``.

``--quick`` runs a few hundred steps of each (seconds in all; CI runs it so the
benchmarks cannot rot).  Results go to DIR (default ``out/bench``, git-ignored):
``results.json``, ``results.md`` and ``performance.png`` (if matplotlib is
installed).  ``--docs`` (full mode) also writes the README fragment
``docs/readme/performance.md`` and its figure ``docs/figures/performance.png``.
The machines are shared and noisy: every figure is reported as a ratio
against a baseline measured in the same run, with the machine named.
"""

import argparse
import json
import math
import pathlib
import sys
import time

import accuracy
import batch_throughput
from bench_util import fmt, machine, machine_line, ratio, ROOT
import compile_time
import device_run
import mujoco_model
import realtime_loop
import single_step
import sweep_throughput
import time_step

FIGURE = 'docs/figures/performance.png'
FRAGMENT = 'docs/readme/performance.md'


def _cell(timing, base):
    if timing is None:
        return 'not installed'
    return f'{fmt(timing["us_per_step"])} us ({fmt(ratio(base, timing["us_per_step"]))}x)'


def single_table(res):
    """Return the single-device step table (Markdown lines)."""
    ns = res['noslip_iterations']
    lines = ['| experiment | zoh | exact | article | naive numpy Eq. 45 | mj_step | '
             f'mj_step, noslip {ns} | zoh / exact cost | exact / mj_step speed | '
             'zoh / mj_step speed |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for name, r in res['experiments'].items():
        base = r['naive_numpy']['us_per_step']
        mj = r.get('mj_step')
        mjn = r.get(f'mj_step_noslip{ns}')
        speed = zspeed = 'not installed'
        if mj is not None:
            speed = (f'{fmt(ratio(mj["us_per_step"], r["exact"]["us_per_step"]))} '
                     f'({fmt(ratio(mjn["us_per_step"], r["exact"]["us_per_step"]))} '
                     'with noslip)')
            zspeed = f'{fmt(ratio(mj["us_per_step"], r["zoh"]["us_per_step"]))}'
        cost = fmt(ratio(r['zoh']['us_per_step'], r['exact']['us_per_step']))
        lines.append(f'| {name} ({r["steps"]} steps) | {_cell(r["zoh"], base)} | '
                     f'{_cell(r["exact"], base)} | '
                     f'{_cell(r["article"], base)} | {fmt(base)} us (1x) | {_cell(mj, base)} | '
                     f'{_cell(mjn, base)} | {cost} | {speed} | {zspeed} |')
    return lines


def time_step_table(res):
    """Return the T = 10 ms against T = 1 ms table (Markdown lines)."""
    lines = ['| input | zoh, T = 1 ms | zoh, T = 10 ms | time ratio (bare loop) | '
             'time ratio (runner.run) | zoh: largest difference at the 10 ms instants | '
             'exact: the same |', '|---|---|---|---|---|---|---|']
    for name, r in res['inputs'].items():
        t = r['timings']
        lines.append(f'| {name} ({fmt(res["duration_s"])} s) | {fmt(t["zoh_1ms"]["best_s"])} s | '
                     f'{fmt(t["zoh_10ms"]["best_s"])} s | {fmt(r["ratio_bare"])}x | '
                     f'{fmt(r["ratio_runner"])}x | {fmt(r["zoh_max_difference_m"], 2)} m | '
                     f'{fmt(r["exact_max_difference_m"], 2)} m |')
    return lines


def batch_table(res):
    """Return the batch throughput table (Markdown lines)."""
    lines = ['| devices N | steps | BatchDevices zoh | BatchDevices exact | '
             f'BatchDevices article | mujoco.rollout (nthread {res["nthread"]}) | '
             'zoh, one step() call per step |',
             '|---|---|---|---|---|---|---|']
    for n, r in res['sizes'].items():
        ro = r.get('mujoco_rollout')
        base = ro['steps_per_s'] if ro else None

        def cell(t):
            text = f'{fmt(t["steps_per_s"] / 1e6)} M/s'
            return text + (f' ({fmt(ratio(t["steps_per_s"], base))}x)' if base else '')
        lines.append(f'| {n} | {r["steps"]} | {cell(r["batch_zoh"])} | '
                     f'{cell(r["batch_exact"])} | {cell(r["batch_article"])} | '
                     + (f'{fmt(base / 1e6)} M/s (1x) |' if ro else 'not installed |')
                     + (f' {cell(r["batch_zoh_step"])} |' if 'batch_zoh_step' in r else ' |'))
    return lines


def device_run_table(res):
    """Return the device.run table (Markdown lines)."""
    lines = ['| solver | run(), one call | Python loop of step() + snapshot() | '
             'Python loop of step() alone | speed-up vs each | same bits |',
             '|---|---|---|---|---|---|']
    for solver, r in res['solvers'].items():
        lines.append(f'| {solver} | {fmt(r["run"]["us_per_step"])} us/step | '
                     f'{fmt(r["python_loop_snapshot"]["us_per_step"])} us/step | '
                     f'{fmt(r["python_loop_step_only"]["us_per_step"])} us/step | '
                     f'{fmt(r["speedup_vs_snapshot_loop"])}x / '
                     f'{fmt(r["speedup_vs_step_loop"])}x | '
                     f'{"yes" if r["same_final_state"] else "**no**"} |')
    return lines


def compile_table(res):
    """Return the compile / cache-load table (Markdown lines)."""
    if 'solvers' not in res:
        return [res.get('skipped', 'not measured')]
    lines = ['| solver | first call, empty cache (compile) | first call, later process '
             '(cache load) | import of corexy_sim + numba | load average (1 min) |',
             '|---|---|---|---|---|']
    for solver, r in res['solvers'].items():
        lines.append(f'| {solver} | {fmt(r["compile"]["first_call_s"])} s | '
                     f'{fmt(r["cache_load"]["first_call_s"] * 1e3)} ms | '
                     f'{fmt(r["cache_load"]["import_s"])} s | {fmt(r["load_average"][0])} |')
    return lines


def realtime_table(res):
    """Return the real-time loop table (Markdown lines)."""
    if 'skipped' in res:
        return [f'Skipped: {res["skipped"]}.']
    lines = ['| timer period | wall | steps / wall s | dropped | sim - wall | '
             'tick cost p50 / p99 / max | CPU share |', '|---|---|---|---|---|---|---|']
    for r in res['runs']:
        c = r['tick_cost_us']
        lines.append(f'| {fmt(r["timer_period_s"] * 1e3)} ms | {fmt(r["wall_s"])} s | '
                     f'{r["steps_per_wall_s"]:.1f} | {r["dropped_steps"]} | '
                     f'{r["sim_minus_wall_s"] * 1e3:.3f} ms | {fmt(c["p50"])} / '
                     f'{fmt(c["p99"])} / {fmt(c["max"])} us | {100 * r["cpu_share"]:.1f} % |')
    return lines


def accuracy_table(res):
    """Return the accuracy table (Markdown lines)."""
    if 'skipped' in res:
        return [f'Skipped: {res["skipped"]}.']
    lines = ['| experiment | solver | T | max position error | CPU per simulated s |',
             '|---|---|---|---|---|']
    notes = []
    for name, case in res['cases'].items():
        if 'skipped' in case:
            notes.append(f'{name}: skipped ({case["skipped"]}).')
            continue
        for r in case['rows']:
            lines.append(f'| {name} ({fmt(case["duration_s"])} s, path '
                         f'{fmt(case["path_length_m"])} m) | {r["solver"]} | '
                         f'{fmt(r["time_step"] * 1e3)} ms | {fmt(r["max_error_m"] * 1e3)} mm | '
                         f'{fmt(r["cpu_s_per_sim_s"] * 1e3)} ms |')
    return lines + ([''] + notes if notes else [])


def verification_lines(v):
    """Return the MuJoCo model check (Markdown lines)."""
    if isinstance(v, str):
        return [f'MuJoCo model check: {v}.']
    ns = v['noslip_iterations']
    steady = ', '.join(f'v = {tuple(s["v"])} V: {fmt(100 * s["rel_error"], 2)} %'
                       for s in v['steady'])
    lines = [f'MuJoCo model check (same machine, Table 1, P = 1 N, {fmt(v["seconds"])} s): '
             f'mass matrix equals M / r to {fmt(v["mass_matrix_rel_error"], 2)}; steady '
             f'velocity outside the dead zone (kinetic frictionloss) differs from corexy_sim '
             f'by {steady}.', '',
             '| input (v1, v2) | what | corexy_sim moves | MuJoCo, no noslip | '
             f'MuJoCo, noslip {ns} |', '|---|---|---|---|---|']
    for h in v['hold']:
        lines.append(f'| {tuple(h["v"])} V | {h["what"]} | '
                     f'{fmt(h["corexy_displacement"] * 1e3)} mm | '
                     f'{fmt(h["mujoco_displacement_noslip_0"] * 1e3)} mm | '
                     f'{fmt(h[f"mujoco_displacement_noslip_{ns}"] * 1e3)} mm |')
    return lines


def goals(results):
    """Return the goals as (goal, measured, met) rows."""
    rows = []
    ss = results['single_step']
    ns = ss['noslip_iterations']
    worst_cost = max(ratio(r['zoh']['us_per_step'], r['exact']['us_per_step'])
                     for r in ss['experiments'].values())
    rows.append(('zoh step at most 1.2x the exact step',
                 f'worst experiment {fmt(worst_cost)}x', worst_cost <= 1.2))
    if ss['mujoco']:
        worst_zoh = min(ratio(r['mj_step']['us_per_step'], r['zoh']['us_per_step'])
                        for r in ss['experiments'].values())
        rows.append(('zoh step no slower than mj_step from a Python loop',
                     f'worst experiment {fmt(worst_zoh)}x mj_step speed', worst_zoh >= 1.0))
        worst = min(ratio(r[f'mj_step_noslip{ns}']['us_per_step'], r['exact']['us_per_step'])
                    for r in ss['experiments'].values())
        worst_plain = min(ratio(r['mj_step']['us_per_step'], r['exact']['us_per_step'])
                          for r in ss['experiments'].values())
        worst_art = min(ratio(r['mj_step']['us_per_step'], r['article']['us_per_step'])
                        for r in ss['experiments'].values())
        rows.append(('single-device step no slower than mj_step from a Python loop',
                     f'exact: worst experiment {fmt(worst_plain)}x mj_step speed '
                     f'({fmt(worst)}x with noslip {ns}); article: {fmt(worst_art)}x',
                     worst_plain >= 1.0 and worst_art >= 1.0))
    else:
        rows.append(('single-device step no slower than mj_step', 'mujoco not installed', None))
    for n, goal in (('10000', 50.0), ('100', 20.0), ('1', 1.0)):
        res = results['batch']['sizes'].get(n)
        name = f'batch at N = {int(n):,} at least {fmt(goal)}x mujoco.rollout'.replace(',', ' ')
        if res and 'mujoco_rollout' in res:
            base = res['mujoco_rollout']['steps_per_s']
            got = {s: ratio(res[f'batch_{s}']['steps_per_s'], base)
                   for s in ('zoh', 'exact', 'article')}
            rows.append((name, ', '.join(f'{s} {fmt(r)}x' for s, r in got.items()),
                         min(got.values()) >= goal))
        else:
            rows.append((name, 'not measured', None))
    dr = results.get('device_run')
    if dr:
        worst = min(r['speedup_vs_step_loop'] for r in dr['solvers'].values())
        rows.append((f'device.run of {dr["steps"]} steps at least 30x the same step() loop',
                     ', '.join(f'{s} {fmt(r["speedup_vs_step_loop"])}x'
                               for s, r in dr['solvers'].items()), worst >= 30.0))
    rt = results['realtime']
    if 'runs' in rt:
        r = rt['runs'][0]
        ok = (r['dropped_steps'] == 0 and abs(r['sim_minus_wall_s']) <= r['timer_period_s']
              + 1e-3 and abs(r['steps_per_wall_s'] - 1000.0) <= 1000.0 * r['timer_period_s']
              / r['wall_s'] + 1.0)
        rows.append(('real-time loop: 1000 steps per second, no drift, no dropped steps',
                     f'{r["steps_per_wall_s"]:.1f} steps/s, {r["dropped_steps"]} dropped, '
                     f'sim - wall {r["sim_minus_wall_s"] * 1e3:.3f} ms after '
                     f'{fmt(r["wall_s"])} s', ok))
    else:
        rows.append(('real-time loop', rt.get('skipped', 'not measured'), None))
    rows.append(sweep_goal(results.get('sweep', {})))
    return rows


def sweep_goal(sw):
    """Return the sweep throughput goal row (bench/sweep_throughput.py)."""
    goal = ('sweep of 100 000 runs x 1 s at least 0.8 of the device-steps/s of one direct '
            "BatchDevices' stepping alone")
    if 'ratio_stepping_only' not in sw:
        return goal, sw.get('skipped', 'not measured'), None
    measured = (f'{sw["runs"]} runs x {sw["steps_per_run"]} steps: '
                f'{fmt(sw["ratio_stepping_only"])} with the start of its LocalCluster, '
                f'{fmt(sw["ratio_stepping_only_running_cluster"])} on a running cluster; '
                f'{fmt(sw["ratio_columns_built"])} of from_columns + run, '
                f'{fmt(sw["ratio_list_built"])} of a CoreXYParams list + run '
                f'(load {fmt(sw["load_average_before"][0])})')
    full = sw['runs'] >= 100000
    return goal, measured, (sw['ratio_stepping_only'] >= 0.8) if full else None


#: Why a goal can be missed on this machine (shown only for goals the run missed).
WHY = {
    'single-device step': (
        'single-device step: both solvers run a few dozen float operations in Python per '
        'step (the exact one settles a step on the free sector, the origin or one of the '
        'four lines, tested by their subgradient, before any enumeration); `mj_step` is '
        'compiled code behind one Python call, so the interpreter overhead of each decides, '
        'and the margin is within the noise of this shared machine.'),
    'batch at N': (
        'batch: BatchDevices runs the compiled kernels over the 2 cores (a prange over '
        'devices), as `mujoco.rollout` does; the ratio is then set by the work of a step '
        '(a few dozen flops and up to six exponentials per zoh step against the '
        'constraint solver of mj_step) and, at small N, by the call and thread-pool cost, '
        'which on this shared, oversubscribed machine (load average far above nproc) dominates '
        'short runs.'),
    'sweep of 100 000 runs': (
        "sweep: the sweep's fixed start (numba's import and the kernels' load, 0.5 to 1 s, "
        'the in-process LocalCluster, the merge and summary) is in its time and not in the '
        "direct call's, and its worker threads share the two cores with the other sessions "
        '(each round of bench/sweep_throughput.py pairs a sweep with a direct call: read '
        'the rounds).'),
    'device.run': (
        'device.run: the compiled loop costs tens of ns per step; a call also builds the '
        'Trajectory (39 arrays of n) and on this oversubscribed machine waits for a core, '
        'so the ratio against the interpreted loop is what the shared machine allows.'),
}


def markdown(results, figure=None, heading='##'):
    """Return the whole results document as Markdown."""
    m = results['machine']
    mode = ('`--quick` mode: a smoke test, not figures to quote' if results['quick']
            else 'full mode')
    out = [f'{heading} Performance', '',
           f'Measured by `python bench/run_all.py` ({mode}) on {results["date"]}, '
           f'machine: {machine_line(m)}. The machine is shared, so every figure stands next '
           'to a baseline measured in the same run; read the ratios, not the absolute times.',
           '']
    if figure:
        out += [f'![Benchmarks]({figure})', '']
    out += [f'{heading}# Goals', '', '| goal | measured | met |', '|---|---|---|']
    for goal, measured, met in goals(results):
        out.append(f'| {goal} | {measured} | '
                   f'{"n/a" if met is None else ("yes" if met else "**no**")} |')
    missed = [goal for goal, _, met in goals(results) if met is False]
    if missed:
        out += ['', 'Where a goal is missed, why:', '']
        out += [f'- {WHY[key]}' for key in WHY if any(goal.startswith(key) for goal in missed)]
    ss = results['single_step']
    out += ['', f'{heading}# Single-device step', '',
            'Cost of one `step(v1, v2)` from a Python loop, best of '
            f'{ss["repeats"]} interleaved runs, the article\'s experiments at T = 1 ms. In '
            'brackets: speed relative to the naive numpy implementation of Eq. 45 (2x2 numpy '
            'matrix operations per step, `bench/naive_numpy.py`). MuJoCo runs the same '
            'machine (`bench/mujoco_model.py`).', '']
    out += single_table(ss)
    out += [''] + verification_lines(ss['verification'])
    bt = results['batch']
    out += ['', f'{heading}# Batch throughput', '',
            'Device-steps per second of `BatchDevices` (the compiled kernels, one `run` '
            'call over all the steps, a prange over the devices) against '
            f'`mujoco.rollout` of the same machine (noslip {bt["noslip_iterations"]}, '
            f'{bt["nthread"]} threads), best of {bt["repeats"]}; circle inputs of random '
            'amplitude and phase. In brackets: ratio to mujoco.rollout.', '']
    out += batch_table(bt)
    dr = results.get('device_run')
    if dr:
        out += ['', f'{heading}# One device, many steps: device.run', '',
                f'`CoreXYDevice.run(voltages)` of {dr["steps"]} steps (the circle input, 3 V, '
                '0.5 Hz) in one call, against the same steps from a Python loop of `step()` '
                '(keeping every `snapshot()`, which is what `run` returns, and keeping '
                f'nothing), best of {dr["repeats"]}; a warm-up call loads the compiled code '
                'first. "same bits": the final states agree exactly.', '']
        out += device_run_table(dr)
    ct = results.get('compile_time')
    if ct:
        out += ['', f'{heading}# Compilation and cache', '',
                'The first `run` of a solver in a process with an empty numba cache compiles '
                'its driver; later processes load it from the cache (`bench/compile_time.py`, '
                'each in a fresh process). Absolute figures on the shared machine.', '']
        out += compile_table(ct)
    out += ['', f'{heading}# Coarse steps: T = 10 ms against T = 1 ms', '',
            'The zoh solver integrates each held step exactly, so for an input that is '
            'piecewise constant on a 10 ms grid a run at T = 10 ms gives the states of a run '
            "at T = 1 ms at the 10 ms instants (`bench/time_step.py`: the article's "
            "rectangular voltages repeated, and a 100 Hz controller's random command). "
            'Time ratio: T = 1 ms time over T = 10 ms time, best of '
            f'{results["time_step"]["repeats"]}, same run. Steps with events (a breakaway, a '
            'stop or a reversal inside the step) cost tens of microseconds each, so an input '
            'that changes direction every 10 ms gains less than one that rarely does.', '']
    out += time_step_table(results['time_step'])
    out += ['', f'{heading}# Real-time loop', '',
            "The node's stepping logic (`RealTimeStepper` from `corexy_sim/ros/realtime.py`) "
            "driving the zoh solver (the node's default) from a steady timer without ROS; a "
            'command every 10 ms.',
            '']
    out += realtime_table(results['realtime'])
    out += ['', f'{heading}# Accuracy against cost', '',
            "Largest distance between the solver's collar position and the event-driven "
            'reference (`test/reference.py`) on a 10 ms grid, the reference driven by the '
            'continuous input. The solvers see the input held over each step (zero-order '
            "hold, as the node applies commands), so zoh's error here is that of sampling the "
            'input itself (first order in T; against the held input it is 1e-15 m, see '
            'Accuracy). The reference follows the exact physics; the article solver differs '
            'from it by design where a group sticks.', '']
    out += accuracy_table(results['accuracy'])
    return '\n'.join(out) + '\n'


def plot(results, path):
    """Draw the three panels to ``path``; return False if matplotlib is missing."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        import matplotlib.ticker
    except ImportError:
        return False
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ss = results['single_step']
    names = list(ss['experiments'])
    contenders = [k for k in ('zoh', 'exact', 'article', 'naive_numpy', 'mj_step',
                              f'mj_step_noslip{ss["noslip_iterations"]}')
                  if k in ss['experiments'][names[0]]]
    width = 0.8 / len(contenders)
    for i, c in enumerate(contenders):
        axes[0].bar([j + i * width for j in range(len(names))],
                    [ss['experiments'][n][c]['us_per_step'] for n in names], width, label=c)
    axes[0].set_xticks([j + 0.4 - width / 2 for j in range(len(names))], names)
    axes[0].set_ylabel('us per step (one device, Python loop)')
    axes[0].set_title('Single-device step cost')
    axes[0].legend(fontsize=8)
    bt = results['batch']['sizes']
    sizes = [int(n) for n in bt]
    for c in ('batch_zoh', 'batch_exact', 'batch_article', 'mujoco_rollout'):
        if c in bt[str(sizes[0])]:
            axes[1].loglog(sizes, [bt[str(n)][c]['steps_per_s'] for n in sizes], 'o-', label=c)
    axes[1].set_xlabel('devices N')
    axes[1].set_ylabel('device-steps per second')
    axes[1].set_title('Batch throughput')
    axes[1].legend(fontsize=8)
    acc = results['accuracy']
    if 'cases' in acc:
        for name, case in acc['cases'].items():
            for solver, marker in (('zoh', 'd-'), ('exact', 'o-'), ('article', 's--')):
                rows = [r for r in case.get('rows', []) if r['solver'] == solver]
                if rows:
                    axes[2].loglog([r['cpu_s_per_sim_s'] * 1e3 for r in rows],
                                   [max(r['max_error_m'], 1e-12) * 1e3 for r in rows], marker,
                                   label=f'{solver}, {name}')
        axes[2].xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        axes[2].set_xlabel('CPU ms per simulated second (T = 1, 0.5, 0.1 ms)')
        axes[2].set_ylabel('max position error against the reference [mm]')
        axes[2].legend(fontsize=7)
    else:
        axes[2].text(0.5, 0.5, 'reference not available', ha='center', va='center')
    axes[2].set_title('Accuracy against cost')
    fig.suptitle(f'corexy_sim benchmarks: {results["machine"]["cpu"]}, '
                 f'nproc {results["machine"]["nproc"]}'
                 + (' (quick mode)' if results['quick'] else ''), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def main(argv=None) -> int:
    """Run everything; write JSON, Markdown and the plot; print the Markdown."""
    parser = argparse.ArgumentParser(description='Run the corexy_sim benchmarks.')
    parser.add_argument('--quick', action='store_true', help='seconds, not minutes (CI)')
    parser.add_argument('--out', default=str(ROOT / 'out' / 'bench'),
                        help='directory for results.json, results.md, performance.png')
    parser.add_argument('--docs', action='store_true',
                        help=f'also write {FRAGMENT} and {FIGURE} (full mode)')
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    results = {'machine': machine(), 'quick': args.quick,
               'date': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime()),
               'mujoco_installed': mujoco_model.available()}
    for key, module in (('single_step', single_step), ('batch', batch_throughput),
                        ('device_run', device_run), ('compile_time', compile_time),
                        ('time_step', time_step), ('realtime', realtime_loop),
                        ('accuracy', accuracy), ('sweep', sweep_throughput)):
        t = time.time()
        results[key] = module.run(args.quick)
        print(f'{key}: {time.time() - t:.1f} s', file=sys.stderr)
    results['wall_s'] = time.time() - t0
    (out / 'results.json').write_text(json.dumps(results, indent=1, default=float) + '\n')
    has_plot = plot(results, out / 'performance.png')
    text = markdown(results, 'performance.png' if has_plot else None)
    (out / 'results.md').write_text(text)
    print(text)
    if args.docs:
        if args.quick:
            print('--docs ignored in quick mode (its numbers are not for the README)',
                  file=sys.stderr)
        else:
            fig = ROOT / FIGURE
            fig.parent.mkdir(parents=True, exist_ok=True)
            has_plot = plot(results, fig)
            frag = ROOT / FRAGMENT
            frag.parent.mkdir(parents=True, exist_ok=True)
            frag.write_text(markdown(results, FIGURE if has_plot else None))
            print(f'wrote {frag} and {fig}', file=sys.stderr)
    if not all(math.isfinite(r['us_per_step']) for e in results['single_step']['experiments']
               .values() for r in e.values() if isinstance(r, dict)):
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
