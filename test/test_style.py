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


@pytest.mark.linter
@pytest.mark.flake8
def test_flake8():
    pytest.importorskip('flake8', reason='flake8 is installed by .ci/run (pip install .[test])')
    result = subprocess.run([sys.executable, '-m', 'flake8', *map(str, _python_files())],
                            cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    pytest.importorskip('pydocstyle', reason='pydocstyle is installed by .ci/run')
    result = subprocess.run([sys.executable, '-m', 'pydocstyle', '--ignore=' + ','.join(
        PEP257_IGNORE), *map(str, _python_files())], cwd=ROOT, capture_output=True, text=True)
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
