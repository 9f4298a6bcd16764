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
Copy the generated README fragments into README.md between their markers.

Fragments under docs/readme/ are written by the scripts that measure them
(make_accuracy.py, bench/run_all.py --docs) or by hand; README.md holds each
between ``<!-- BEGIN docs/readme/NAME.md -->`` and ``<!-- END docs/readme/NAME.md -->``.
Run ``python3 docs/readme/assemble.py`` after regenerating a fragment;
test/test_readme.py checks that README.md is up to date.

Tables that the code defines (the node's topics and its own parameters) are
held in a fragment between ``<!-- BEGIN table NAME -->`` and
``<!-- END table NAME -->``; this script rewrites them from :data:`TABLES`
first, in the fragment files too, so the README cannot drift from the code.
"""

import importlib
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
README = ROOT / 'README.md'
_BLOCK = re.compile(r'(<!-- BEGIN (docs/readme/[\w.-]+\.md) -->\n)(.*?)(<!-- END \2 -->)', re.S)
_TABLE = re.compile(r'(<!-- BEGIN table ([\w.-]+) -->\n)(.*?)(<!-- END table \2 -->)', re.S)
#: Generated tables: name -> (module, function returning Markdown).
TABLES = {
    'topics': ('corexy_sim.ros.topics', 'markdown_table'),
    'node_parameters': ('corexy_sim.ros.node_params', 'markdown_table'),
    'launch_arguments': ('corexy_sim.ros.launch_actions', 'markdown_table'),
}


def table(name: str) -> str:
    """
    Return a generated table by its name in :data:`TABLES`.

    :param name: e.g. ``topics``
    """
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    module, function = TABLES[name]
    return getattr(importlib.import_module(module), function)()


def fill_tables(text: str) -> str:
    """
    Return fragment text with every generated table rewritten from the code.

    :param text: a fragment's text
    """
    def fill(match):
        return match.group(1) + table(match.group(2)).strip('\n') + '\n' + match.group(4)
    return _TABLE.sub(fill, text)


def assemble(text: str) -> str:
    """
    Return README text with every marked block replaced by its fragment.

    :param text: the README's current text
    """
    def fill(match):
        fragment = (ROOT / match.group(2)).read_text(encoding='utf-8')
        return match.group(1) + fill_tables(fragment).strip('\n') + '\n' + match.group(4)
    return _BLOCK.sub(fill, text)


def main() -> int:
    """Rewrite the fragments' tables and README.md in place; print the fragments it holds."""
    text = README.read_text(encoding='utf-8')
    for match in _BLOCK.finditer(text):
        path = ROOT / match.group(2)
        fragment = path.read_text(encoding='utf-8')
        filled = fill_tables(fragment)
        if filled != fragment:
            path.write_text(filled, encoding='utf-8')
            print('tables rewritten in', match.group(2))
    README.write_text(assemble(text), encoding='utf-8')
    for match in _BLOCK.finditer(text):
        print('included', match.group(2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
