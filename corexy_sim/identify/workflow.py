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
The two steps a user runs, as functions: :func:`identify_to_folder` and :func:`excite_to_folder`.

The ``corexy-sim identify`` and ``excite`` verbs only parse their options and
call these.  Every check that can fail on the user's input runs before anything
is written (free names and set, options, the output folder, every recording),
and the outputs appear whole or not at all.
"""

import math
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

from corexy_sim.errors import InputError
from corexy_sim.identify import commands
from corexy_sim.identify.readers import read_recordings, Topics
from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES
from corexy_sim.offline.output import check_out

#: ``corexy-sim excite`` without ``--duration`` [s]: the issue's benchmark length
#: (the sliding part and eight breakaway ramps of four pieces each fit well).
DEFAULT_DURATION = 60.0


def parse_free(text: Optional[str]) -> Tuple[str, ...]:
    """
    Return the free set of ``--free NAME,...`` (None: the default set).

    :raises InputError: naming a name that is not a parameter, or a repeated one
    """
    from corexy_sim.identify.fit import DEFAULT_FREE
    if text is None:
        return tuple(DEFAULT_FREE)
    names = [n.strip() for n in text.split(',') if n.strip()]
    if not names:
        raise InputError('--free', text, 'must name at least one parameter, e.g. '
                         'rotor_inertia,back_emf_constant')
    for name in names:
        if name not in PARAMETER_NAMES:
            raise InputError('--free', name, 'is not a parameter; the parameters: '
                             + ', '.join(PARAMETER_NAMES))
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InputError('--free', ','.join(repeated), 'is given twice')
    return tuple(names)


def parse_delay(text: Union[str, float]) -> Union[str, float]:
    """
    Return ``--delay``: ``'auto'`` or a number of seconds >= 0.

    :raises InputError: on anything else
    """
    if isinstance(text, str) and text.strip().lower() == 'auto':
        return 'auto'
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise InputError('--delay', text, "must be 'auto' or a number of seconds in [0, 1]")
    return value


def identify_to_folder(paths: Sequence[str], prior: CoreXYParams, out: str,
                       free: Sequence[str], delay: Union[str, float] = 0.0,
                       holdout: float = 0.25, topics: Topics = Topics(), force: bool = False,
                       progress: Optional[Callable[[str], None]] = None,
                       prior_file: Optional[str] = None):
    """
    Read recordings, fit the free parameters, write the results into ``out``.

    :param paths: rosbag2 folders and CSV files of one machine
    :param prior: the parameters the fit starts from; the others stay as they are
    :param out: the output folder (``params.yaml``, ``report.json``, ``report.md``,
        ``fit.png``)
    :param free: the names to fit
    :param delay: the transport delay [s], or ``'auto'``
    :param holdout: share of each recording, at its end, kept out of the fit
    :param topics: topic names (None: found by type and joint names)
    :param force: replace a non-empty ``out`` whole
    :param progress: called with a line per stage
    :param prior_file: the prior's file (it must stay outside ``out``)
    :returns: the :class:`~corexy_sim.identify.fit.IdentificationResult`
    :raises InputError: on a bad recording, option or free set (nothing written)
    :raises corexy_sim.offline.output.OutputError: if ``out`` cannot be used
    """
    from corexy_sim.identify.fit import check_free_set, identify
    if isinstance(holdout, bool) or not isinstance(holdout, (int, float)) \
            or not 0.0 <= holdout <= 0.5:
        raise InputError('--holdout', holdout, 'must be a number in [0, 0.5]')
    check_free_set(list(free), prior)
    if not paths:
        raise InputError('RECORDING', '', 'give at least one rosbag2 folder or CSV file')
    inputs = list(paths) + ([prior_file] if prior_file else [])
    real = check_out(out, force=force, inputs=inputs)
    say = progress or (lambda line: None)
    recordings = read_recordings(list(paths), topics)
    for rec in recordings:
        m = rec.meta
        say(f'read {rec.source}: {m.get("samples")} samples, {rec.duration:.3f} s, voltages '
            f'from {m.get("voltage_source")}' + (f', {m["gaps"]} gaps' if m.get('gaps') else ''))
    result = identify(recordings, prior, list(free), delay=delay, holdout=holdout,
                      progress=progress)
    result.write(real, force=True)
    return result


def excite_to_folder(out: str, params: CoreXYParams, duration: float = DEFAULT_DURATION,
                     seed: int = 0, kind: str = 'joint_commands', namespace: str = '',
                     force: bool = False, params_file: Optional[str] = None,
                     refine: Optional[str] = None) -> Dict[str, object]:
    """
    Design the identification input and write it as a scenario and a command bag.

    :param out: the output folder (``excitation.csv``, ``scenario.yaml``, ``bag/``)
    :param params: the prior: the excitation is designed for it (dead zone, limits)
    :param duration: its length [s]
    :param seed: seed of its random level sequence
    :param kind: the command topic of the bag (:data:`corexy_sim.identify.commands.COMMAND_KINDS`)
    :param namespace: the namespace of the node it drives
    :param force: replace a non-empty ``out`` whole
    :param params_file: the file the parameters came from (kept outside ``out``)
    :param refine: a first fit's ``report.json`` (or the folder holding it): design a
        second pass of fine ramps across its facet brackets (``params`` should then
        be that fit's ``params.yaml``)
    :returns: what :func:`corexy_sim.identify.commands.write_excitation` returns
    :raises InputError: on a bad option (nothing written)
    """
    from corexy_sim.identify.excitation import design_excitation
    if kind not in commands.COMMAND_KINDS:
        raise InputError('--command', kind, 'must be one of: '
                         + ', '.join(commands.COMMAND_KINDS))
    inputs: List[str] = [params_file] if params_file else []
    brackets = None
    if refine is not None:
        refine, brackets = _fit_brackets(refine, params)
        inputs.append(refine)
    check_out(out, force=force, inputs=inputs)
    volts = design_excitation(params, duration, seed, brackets=brackets)
    return commands.write_excitation(
        out, volts, params, kind=kind, namespace=namespace, force=force, inputs=inputs,
        description=f'identification excitation, {duration:g} s, seed {seed}'
                    + (f', second pass from {refine}' if refine else '') + ' (corexy-sim excite)')


def _fit_brackets(path: str, params: CoreXYParams) -> Tuple[str, list]:
    """Read a first fit's facet brackets from its report.json; return (path, brackets)."""
    import json
    import os
    from corexy_sim.identify.excitation import refinement_brackets
    if os.path.isdir(path):
        path = os.path.join(path, 'report.json')
    try:
        with open(path, encoding='utf-8') as f:
            report = json.load(f)
        raw = report['info']['support_brackets_Nm']
        lower = [float(raw[g][0]) for g in 'xyuw']
        upper = [math.inf if raw[g][1] is None else float(raw[g][1]) for g in 'xyuw']
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        raise InputError('--refine', path, 'must be a report.json written by corexy-sim '
                         f'identify (with info.support_brackets_Nm): {exc}')
    return path, refinement_brackets(params, lower, upper)
