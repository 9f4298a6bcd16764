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
The errors corexy_sim raises, one family for every user mistake.

Every rejection of a value is a :class:`CoreXYError` (a ``ValueError``), so a
caller can catch them all at once; :class:`ParameterError` and
:class:`InputError` carry the offending ``name``, ``value`` and ``rule`` as
fields.  A missing optional library is a :class:`MissingExtra` (an
``ImportError``) whose message ends with the install command.
"""

import reprlib
import types
from typing import Any

#: How to get the optional libraries of the offline side (scenario files, bags, plots).
#: corexy_sim is installed from its source folder (it is on no package index), so the
#: hint names the command that works there.
OFFLINE_EXTRA = 'pip install ".[offline]" in the corexy_sim source folder'


def short_repr(value: Any, limit: int = 60) -> str:
    """
    Return ``repr(value)``, shortened if longer than ``limit`` characters (a huge int).

    Bounded in time and memory whatever ``value`` is: a huge integer is never
    converted to decimal (Python refuses beyond 4300 digits), and a container
    is shown only to a few items and levels (a YAML alias bomb shares one list
    a billion times; its full repr would never end).

    :param value: anything
    :param limit: the longest repr kept whole
    """
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 190:
        # About 57 digits or more: the exact digits say nothing more than their count.
        digits = int(value.bit_length() * 0.30102999566398120) + 1
        sign = '-' if value < 0 else ''
        return f'{sign}an integer of about {digits} digits (|value| ~ 2**{value.bit_length()})'
    if isinstance(value, (list, tuple, dict, set, frozenset)):
        text = _BOUNDED.repr(value)
    else:
        try:
            text = repr(value)
        except ValueError:  # e.g. a numpy object array holding an int beyond 4300 digits
            shape = getattr(value, 'shape', None)
            text = (f'<{type(value).__name__}' + (f' of shape {shape}' if shape is not None
                                                  else '') + ' holding a huge integer>')
    if len(text) <= limit:
        return text
    return f'{text[:limit - 20]}...{text[-12:]} ({len(text)} characters)'


class _BoundedRepr(reprlib.Repr):

    def repr_int(self, x: int, level: int) -> str:
        return short_repr(x)


_BOUNDED = _BoundedRepr()
_BOUNDED.maxlevel, _BOUNDED.maxlist, _BOUNDED.maxtuple, _BOUNDED.maxdict = 3, 6, 6, 6
_BOUNDED.maxstring, _BOUNDED.maxother, _BOUNDED.maxlong = 40, 40, 40


class CoreXYError(ValueError):
    """Base class: a value given to corexy_sim was rejected; nothing changed."""


class _NamedValueError(CoreXYError):
    """A value broke a rule: ``name``, ``value`` and ``rule`` are kept as fields."""

    def __init__(self, name: str, value: Any, rule: str):
        self.name = name
        self.value = value
        self.rule = rule
        super().__init__(f'{self._subject()} = {short_repr(value)} is invalid: {rule}')

    def _subject(self) -> str:
        return self.name


class ParameterError(_NamedValueError):
    """A parameter value breaks its rule; the message names parameter, value and rule."""

    def _subject(self) -> str:
        return f'parameter {self.name!r}'


class InputError(_NamedValueError):
    """A command or initial state was rejected; the device state is unchanged."""


class ParamsFileError(_NamedValueError):
    """A ROS parameters file breaks rcl's rules (``name`` says where in the file)."""


class MissingExtra(ImportError):
    """
    An optional library is missing; the message says which and how to install it.

    :param library: the importable name, e.g. ``'yaml'``
    :param purpose: what needs it, e.g. ``'reading YAML files'``
    """

    def __init__(self, library: str, purpose: str, extra: str = OFFLINE_EXTRA):
        self.library = library
        self.hint = extra
        super().__init__(f'{purpose} needs the {library!r} library: {extra}', name=library)


def require(module: str, purpose: str) -> types.ModuleType:
    """
    Import an optional library or raise :class:`MissingExtra`.

    :param module: the module to import, e.g. ``'matplotlib.pyplot'``
    :param purpose: what it is needed for, for the message
    :returns: the module
    """
    import importlib
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(module.split('.')[0], purpose) from None
