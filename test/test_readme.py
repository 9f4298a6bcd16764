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


"""The README is for a new user: its parameter table and Python example must match the code."""

import math
import pathlib
import re

from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES, PARAMETER_UNITS

README = pathlib.Path(__file__).resolve().parents[1] / 'README.md'


def _table_rows():
    # The core parameter table: the section '## Parameters' up to the next '## '.
    text = README.read_text(encoding='utf-8')
    section = text.split('\n## Parameters\n', 1)[1].split('\n## ', 1)[0]
    rows = {}
    for line in section.splitlines():
        match = re.match(r'^\| `([a-z_0-9]+)` \|([^|]*)\|([^|]*)\|([^|]*)\|', line)
        if match and match.group(1) in PARAMETER_NAMES:
            rows[match.group(1)] = [cell.strip() for cell in match.groups()[1:]]
    return rows


def test_parameter_table_lists_every_parameter_with_unit_and_default():
    rows = _table_rows()
    defaults = CoreXYParams()
    assert set(rows) == set(PARAMETER_NAMES)
    for name, (symbol, unit, default) in rows.items():
        assert unit == PARAMETER_UNITS[name], name
        value = getattr(defaults, name)
        assert float(default) == value or (math.isinf(value) and default in ('inf', '-inf')), name


def test_python_example_runs():
    text = README.read_text(encoding='utf-8')
    blocks = re.findall(r'```python\n(.*?)```', text, flags=re.S)
    assert blocks, 'the README has a Python example'
    namespace = {}
    exec(compile(blocks[0], 'README.md', 'exec'), namespace)  # noqa: S102
    device = namespace['device']
    # Fig. 6 (P = 1 N, v0 = 2 V) moves: the circle input leaves the dead zone.
    assert device.step_count == 2000
    assert math.hypot(device.x, device.y) > 0.01


def test_readme_holds_the_current_fragments():
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        'assemble', README.parent / 'docs' / 'readme' / 'assemble.py')
    assemble = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(assemble)
    text = README.read_text(encoding='utf-8')
    assert '<!-- BEGIN docs/readme/node.md -->' in text
    assert assemble.assemble(text) == text, 'run python3 docs/readme/assemble.py'


def test_module_table_matches_the_tree():
    # The Development section's table lists every module of the package, and nothing else.
    text = README.read_text(encoding='utf-8')
    section = text.split('\n## Development\n', 1)[1].split('\n## ', 1)[0]
    listed = set(re.findall(r'^\| `([\w/]+\.py)` \|', section, flags=re.M))
    package = README.parent / 'corexy_sim'
    present = {str(p.relative_to(package)) for p in package.rglob('*.py')}
    assert listed == present, (f'missing from the README: {sorted(present - listed)}; '
                               f'not in the tree: {sorted(listed - present)}')


def _slug(heading):
    # GitHub's anchor of a heading: lower case, punctuation dropped, spaces to '-'.
    return re.sub(r'[^\w\- ]', '', heading.strip().lower()).replace(' ', '-')


def test_links_and_anchors_resolve():
    text = README.read_text(encoding='utf-8')
    anchors = {_slug(h) for h in re.findall(r'^#+ (.*)$', text, flags=re.M)}
    dead = [a for a in re.findall(r'\]\(#([^)]+)\)', text) if a not in anchors]
    dead += [f for f in re.findall(r'\]\((?!#|https?:)([^)]+)\)', text)
             if not (README.parent / f).exists()]
    assert not dead, dead


def test_every_path_named_exists():
    # A module, test, script or config named in backquotes is one a reader can open.
    text = README.read_text(encoding='utf-8')
    named = set(re.findall(
        r'`((?:corexy_sim|test|bench|docs|config|scenarios|launch|urdf|security)/[\w./-]+)`',
        text))
    missing = sorted(n for n in named if not (README.parent / n).exists())
    assert not missing, missing


def test_missing_extra_hint_is_the_one_the_code_prints():
    from corexy_sim.errors import OFFLINE_EXTRA
    text = README.read_text(encoding='utf-8')
    row = next(line for line in text.splitlines() if line.startswith('| 1 |'))
    assert f'`{OFFLINE_EXTRA}`' in row, row
