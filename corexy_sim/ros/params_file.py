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

r"""
ROS 2 parameters files (``--params-file``), read and written by rcl's rule, without rclpy.

The one place that decides which entries of a parameters file reach a node,
used by the CLI (``--params``), :mod:`corexy_sim.ros.description`, the launch
files' checks, identification and sweeps.  The rule is the one of ROS 2 Jazzy
(``rcl_yaml_param_parser`` reads the file, rclpy picks the entries):

* An entry's key is the path of mapping keys down to a ``ros__parameters``
  key, joined with ``/``: ``xy: {corexy_sim: {ros__parameters: ...}}`` is
  ``xy/corexy_sim``.  A key without a leading ``/`` counts from the root
  namespace (``corexy_sim`` is ``/corexy_sim``, not ``/xy/corexy_sim``).
* In a key, a ``*`` component stands for exactly one name and a ``**``
  component for any number of names, none included (``/**`` is every node,
  ``/**/corexy_sim`` the node called corexy_sim in any namespace).  rclpy
  turns ``/*`` into the regex ``(/\w+)``, so ``/**`` is ``(/\w+)*``.
* Every entry that matches the node's full name applies.  Entries are applied
  in the order their key first appears in the file; a key given again (for
  example nested once and written out once) updates its first entry in place.
  So a later entry wins over an earlier one, whatever their wildcards.
* Nested mappings under ``ros__parameters`` are dotted parameter names
  (``a: {b: 1}`` is ``a.b``).

What rcl refuses to load (an invalid name, a value where a node name belongs,
an alias, an empty value) is a :class:`corexy_sim.errors.ParamsFileError`
here, so a file this module accepts is one the node starts with.  Values are
typed by PyYAML, which agrees with rcl on the files this package writes and
ships; it reads ``1e3`` as text where rcl reads a double, so write doubles with a
decimal point (``1.0e3``), as the writer does.

:func:`write_params_file` writes the node's format (``/**: ros__parameters:``)
atomically: the file is complete or untouched.
"""

import json
import math
import os
import re
import tempfile
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from corexy_sim.errors import ParamsFileError, require

#: The key under which a node's parameters sit (rcl's PARAMS_KEY).
PARAMS_KEY = 'ros__parameters'
#: The key the writer uses: every node under any namespace and name.
ANY_NODE = '/**'

_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*\Z')
Document = Mapping[str, Any]


def full_name(node_name: str, namespace: str = '') -> str:
    """
    Return a node's fully qualified name, as rclpy forms it.

    :param node_name: e.g. ``'corexy_sim'``
    :param namespace: e.g. ``'xy'``, ``'/xy'`` or ``'/a/b/'``; empty or ``'/'`` for the root
    :returns: e.g. ``'/xy/corexy_sim'``
    :raises ParamsFileError: if the name or a namespace component is not a ROS name
    """
    if not isinstance(node_name, str) or not _NAME.match(node_name):
        raise ParamsFileError('node name', node_name, 'must be a ROS name: letters, digits '
                              'and _, not starting with a digit')
    parts = [p for p in str(namespace).strip('/').split('/') if p] if namespace else []
    for part in parts:
        if not _NAME.match(part):
            raise ParamsFileError('namespace', namespace, 'must be ROS names separated by /')
    return '/' + '/'.join(parts + [node_name])


def entries(document: Optional[Document]) -> List[Tuple[str, Dict[str, Any]]]:
    """
    Return a file's node entries in the order rcl keeps them.

    :param document: the file as loaded by ``yaml.safe_load`` (None: an empty file)
    :returns: ``[(key, parameters), ...]``: each key once (as written, e.g.
        ``'xy/corexy_sim'``), in the order it first appears; parameters are dotted
        names to values, a key given twice merged into its first place
    :raises ParamsFileError: where rcl would refuse the file
    """
    if document is None:
        return []
    if not isinstance(document, Mapping):
        raise ParamsFileError('the file', document, 'must be a mapping of node names to '
                              f'{{{PARAMS_KEY}: ...}}')
    found: Dict[str, Dict[str, Any]] = {}
    _collect(document, [], found)
    return list(found.items())


def _collect(mapping: Mapping, path: List[str], found: Dict[str, Dict[str, Any]]) -> None:
    # Walk the node-name levels of the file down to each ros__parameters.
    for key, value in mapping.items():
        where = '/'.join(path + [str(key)])
        if not isinstance(key, str):
            raise ParamsFileError(f'key {where!r}', key, 'must be a node name or namespace '
                                  '(a string)')
        if key.startswith(PARAMS_KEY):  # rcl compares only the prefix
            if not path:
                raise ParamsFileError(f'key {key!r}', value, 'needs a node name above it')
            node_key = '/'.join(path)
            _check_key(node_key)
            if not isinstance(value, Mapping):
                raise ParamsFileError(f'{node_key}.{key}', value, 'must be a mapping of '
                                      'parameter names to values (rcl refuses an empty one)')
            _flatten(value, '', found.setdefault(node_key, {}), node_key)
        elif isinstance(value, Mapping):
            _collect(value, path + [key], found)
        else:
            raise ParamsFileError(f'key {where!r}', value, 'a value cannot come before '
                                  f'{PARAMS_KEY} (rcl refuses the file)')


def is_params_file(document: Any) -> bool:
    """
    Say whether a loaded YAML document is shaped as a ROS parameters file.

    :param document: any loaded YAML
    :returns: True if some chain of mapping keys leads to a ``ros__parameters`` key
    """
    if not isinstance(document, Mapping):
        return False
    return any((isinstance(key, str) and key.startswith(PARAMS_KEY)) or is_params_file(value)
               for key, value in document.items())


def _check_key(key: str) -> None:
    # rcl's name check (rcl_yaml_param_parser, Jazzy): '/**' alone, or a namespace and a
    # node name whose components are ROS names, '*' or '**'.
    if key == ANY_NODE:
        return
    parts = (key[1:] if key.startswith('/') else key).split('/')
    for part in parts:
        if part not in ('*', '**') and not _NAME.match(part):
            rule = ('has an empty component (a repeated or trailing /)' if not part else
                    'each component must be a ROS name (letters, digits and _, not starting '
                    'with a digit), * (one name) or ** (any names)')
            raise ParamsFileError(f'node key {key!r}', part, rule)


def _flatten(values: Mapping, prefix: str, out: Dict[str, Any], node_key: str) -> None:
    for name, value in values.items():
        if isinstance(name, bool) or not isinstance(name, (str, int, float)):
            raise ParamsFileError(f'{node_key}.{PARAMS_KEY} key', name,
                                  'must be a parameter name')
        dotted = f'{prefix}{name}'
        if isinstance(value, Mapping):
            if not value:
                raise ParamsFileError(f'{node_key}: parameter {dotted!r}', value,
                                      'an empty mapping is no value (rcl refuses it)')
            _flatten(value, dotted + '.', out, node_key)
        elif value is None:
            raise ParamsFileError(f'{node_key}: parameter {dotted!r}', value,
                                  'has no value (rcl refuses the file)')
        else:
            out[dotted] = value


def key_regex(key: str) -> 're.Pattern[str]':
    """
    Return the regex rclpy matches a node's full name against for an entry key.

    :param key: an entry key as written, e.g. ``'xy/*'`` or ``'/**'``
    :returns: a compiled pattern; ``fullmatch`` it against ``/ns/name``
    """
    absolute = key if key.startswith('/') else '/' + key
    # rclpy: find_and_replace(name, "/*", "(/\\w+)"), left to right: '/**' -> '(/\w+)*'.
    return re.compile(r'(/\w+)'.join(absolute.split('/*')), re.ASCII)


def applies(key: str, node_name: str, namespace: str = '') -> bool:
    """
    Say whether an entry key reaches a node.

    :param key: an entry key as written in the file, e.g. ``'/machine_1/corexy_sim'``
    :param node_name: the node's name, e.g. ``'corexy_sim'``
    :param namespace: the node's namespace, e.g. ``'machine_1'``; empty for the root
    """
    return key_regex(key).fullmatch(full_name(node_name, namespace)) is not None


def parameters_for_node(documents: Union[Optional[Document], Sequence[Optional[Document]]],
                        node_name: str, namespace: str = '') -> Dict[str, Any]:
    """
    Return the parameters a node gets from one or more loaded parameters files.

    :param documents: a file as loaded by ``yaml.safe_load``, or a list of them in
        the order of their ``--params-file`` arguments (later files win)
    :param node_name: e.g. ``'corexy_sim'``
    :param namespace: e.g. ``'xy'`` or ``'/xy'``; empty for the root
    :returns: dotted parameter name -> value; empty if no entry applies
    :raises ParamsFileError: where rcl would refuse a file
    """
    merged: Dict[str, Dict[str, Any]] = {}
    for document in _as_list(documents):
        # rcl parses every --params-file into one structure: a key seen in an earlier
        # file keeps its place, its values updated.
        for key, values in entries(document):
            merged.setdefault(key, {}).update(values)
    name = full_name(node_name, namespace)
    out: Dict[str, Any] = {}
    for key, values in merged.items():
        if key_regex(key).fullmatch(name):
            out.update(values)
    return out


def keys_for_node(document: Optional[Document], node_name: str, namespace: str = ''
                  ) -> List[str]:
    """
    Return the entry keys of a file that reach a node, in the order they apply.

    :param document: the file as loaded by ``yaml.safe_load``
    :param node_name: e.g. ``'corexy_sim'``
    :param namespace: e.g. ``'xy'``; empty for the root
    """
    name = full_name(node_name, namespace)
    return [key for key, _ in entries(document) if key_regex(key).fullmatch(name)]


def _as_list(documents: Any) -> List[Any]:
    if documents is None or isinstance(documents, Mapping):
        return [documents]
    if isinstance(documents, (list, tuple)):
        return list(documents)
    raise ParamsFileError('the file', documents, 'must be a mapping of node names to '
                          f'{{{PARAMS_KEY}: ...}}')


def load_document(path: Union[str, os.PathLike]) -> Any:
    """
    Load a parameters file as YAML (the document :func:`parameters_for_node` takes).

    :param path: the file
    :raises MissingExtra: without PyYAML (it is there under ROS and in the offline extra)
    :raises ParamsFileError: if it is not valid YAML, or uses an alias (rcl refuses them)
    :raises OSError: if it cannot be read
    """
    yaml = require('yaml', 'reading a parameters file')
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    try:
        events = list(yaml.parse(text, Loader=yaml.SafeLoader))
    except yaml.YAMLError as e:
        raise ParamsFileError(str(path), '...', f'not valid YAML: {" ".join(str(e).split())}'
                              ) from None
    if any(isinstance(event, yaml.AliasEvent) for event in events):
        raise ParamsFileError(str(path), '*alias', 'rcl does not support YAML aliases')
    return yaml.safe_load(text)


def read_params_file(path: Union[str, os.PathLike], node_name: str, namespace: str = ''
                     ) -> Dict[str, Any]:
    """
    Return the parameters a node gets from a parameters file on disk.

    :param path: the file (``--params-file``)
    :param node_name: e.g. ``'corexy_sim'``
    :param namespace: e.g. ``'xy'``; empty for the root
    :raises ParamsFileError: where rcl would refuse the file
    :raises OSError: if it cannot be read
    """
    return parameters_for_node(load_document(path), node_name, namespace)


def write_params_file(path: Union[str, os.PathLike], parameters: Mapping[str, Any],
                      header: str = '', key: str = ANY_NODE) -> None:
    """
    Write parameters as a node's parameters file, atomically.

    The file is ``KEY: {ros__parameters: {name: value, ...}}`` in the given order;
    it replaces ``path`` only once complete (a temporary file in the same folder,
    then ``os.replace``), so a reader sees the old file or the new one.  Doubles
    keep every bit (``repr``) and are written so that both rcl and PyYAML read a
    double (``1.0e-05``, ``.inf``).

    :param path: the file to write
    :param parameters: parameter name -> bool, int, float, str or a non-empty list
        of one of those types (what a ROS parameter can hold)
    :param header: comment lines put at the top (without ``#``), e.g. where the values
        come from
    :param key: the entry key; default ``/**``, any node under any namespace and name
    :raises ParamsFileError: for a value no ROS parameter can hold, or an invalid key
    :raises OSError: if the folder cannot be written (nothing is left behind)
    """
    _check_key(key)
    lines = [f'# {line}'.rstrip() for line in header.splitlines()]
    lines += [f'{_scalar(key)}:', f'  {PARAMS_KEY}:']
    if not parameters:
        lines[-1] += ' {}'
    for name, value in parameters.items():
        if not isinstance(name, str) or not name:
            raise ParamsFileError('parameter name', name, 'must be a non-empty string')
        lines.append(f'    {_scalar(name)}: {_value(name, value)}')
    _atomic_write(os.fspath(path), '\n'.join(lines) + '\n')


def _value(name: str, value: Any) -> str:
    if isinstance(value, (list, tuple)):
        items = list(value)
        kinds = {_kind(name, item) for item in items}
        if len(kinds) != 1:
            raise ParamsFileError(f'parameter {name!r}', value, 'an array must be non-empty '
                                  'and hold one type (bool, int, float or str)')
        return '[' + ', '.join(_value(name, item) for item in items) + ']'
    kind = _kind(name, value)
    if kind is bool:
        return 'true' if value else 'false'
    if kind is int:
        return str(int(value))
    if kind is float:
        return _double(float(value))
    return _scalar(value)


def _kind(name: str, value: Any) -> type:
    for kind in (bool, int, float, str):
        if isinstance(value, kind):
            return kind
    if hasattr(value, 'item') and getattr(value, 'shape', None) == ():
        return _kind(name, value.item())  # a numpy scalar
    raise ParamsFileError(f'parameter {name!r}', value, 'must be a bool, int, float, str '
                          'or a list of one of those')


def _double(x: float) -> str:
    if math.isnan(x):
        return '.nan'
    if math.isinf(x):
        return '.inf' if x > 0 else '-.inf'
    text = repr(x)
    if 'e' in text and '.' not in text.split('e')[0]:
        # '1e-05': rcl reads a double, PyYAML (YAML 1.1) a string; '1.0e-05' is both.
        mantissa, exponent = text.split('e')
        text = f'{mantissa}.0e{exponent}'
    return text


def _scalar(text: str) -> str:
    # A plain name that YAML reads back as that string stays plain; anything else is
    # double-quoted (JSON's escapes are YAML's), which rcl reads as a string too.
    if re.fullmatch(r'[A-Za-z_/][A-Za-z0-9_./*]*', text) and text.lower() not in _YAML_WORDS:
        return text
    return json.dumps(text)


#: Plain words YAML 1.1 (PyYAML) or rcl would read as a bool or null.
_YAML_WORDS = frozenset(('y', 'n', 'yes', 'no', 'true', 'false', 'on', 'off', 'null', '~'))


def _atomic_write(path: str, text: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix='.' + os.path.basename(path) + '.',
                               suffix='.tmp')
    try:
        with os.fdopen(fd, 'w', encoding='utf-8') as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        # mkstemp makes the file 0600; a params file is as readable as any other.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
