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
The ament lint checks, run without ROS: flake8, pep257 and copyright headers.

flake8 reads the ament_flake8 configuration from setup.cfg; pydocstyle gets
ament_pep257's default ignore list; every Python file must carry the Apache 2.0
header that ament_copyright accepts.
"""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
# Directories with Python sources of this repository (not build output).
SOURCE_DIRS = ('corexy_sim', 'test', 'bench', 'examples', 'launch', 'docs')
# ament_pep257's default ignore list (ament_lint, jazzy).
PEP257_IGNORE = ('D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107',
                 'D203', 'D212', 'D404')


def _python_files():
    files = [ROOT / 'setup.py']
    for name in SOURCE_DIRS:
        files += sorted((ROOT / name).rglob('*.py'))
    return [f for f in files if f.is_file()]


# The plugins whose codes setup.cfg selects (ament_flake8's set); flake8 --version names them.
PINNED_PLUGINS = ('flake8-blind-except', 'flake8-builtins', 'flake8-class-newline',
                  'flake8-comprehensions', 'flake8-deprecated', 'flake8-docstrings',
                  'flake8-quotes', 'flake8_import_order', 'mccabe', 'pycodestyle', 'pyflakes')


@pytest.mark.linter
@pytest.mark.flake8
def test_flake8():
    pytest.importorskip('flake8', reason='flake8 is installed by .ci/run (pip install .[test])')
    # flake8 --version wraps its plugin list anywhere, even inside a name.
    version = ''.join(subprocess.run([sys.executable, '-m', 'flake8', '--version'], cwd=ROOT,
                                     capture_output=True, text=True).stdout.split())
    # A missing plugin would pass its checks silently: the answer must not depend on it.
    missing = [name for name in PINNED_PLUGINS if name not in version]
    assert not missing, f'flake8 plugins selected by setup.cfg are not installed: {missing} ' \
        '(pip install ".[test]")'
    result = subprocess.run([sys.executable, '-m', 'flake8', *map(str, _python_files())],
                            cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    pytest.importorskip('pydocstyle', reason='pydocstyle is installed by .ci/run')
    # pydocstyle (>= 6.2) exempts @property docstrings from D401; ament_pep257 does not, so
    # the property decorators are set to a name nothing uses.
    result = subprocess.run([sys.executable, '-m', 'pydocstyle', '--ignore=' + ','.join(
        PEP257_IGNORE), '--property-decorators=no_property_exemption',
        *map(str, _python_files())], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.linter
@pytest.mark.copyright
def test_copyright_headers():
    missing = []
    for path in _python_files():
        head = path.read_text(encoding='utf-8')[:1200]
        if not ('Copyright' in head and 'Licensed under the Apache License, Version 2.0' in head):
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, 'files without the Apache 2.0 copyright header: ' + ', '.join(missing)
