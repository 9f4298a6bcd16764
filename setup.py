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


from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'corexy_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench', 'bench.*']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
        (os.path.join('share', package_name, 'launch'), glob('launch/*.launch.py')),
        (os.path.join('share', package_name, 'scenarios'), glob('scenarios/*')),
        (os.path.join('share', package_name, 'security'), glob('security/*.xml')),
        (os.path.join('share', package_name, 'urdf'), glob('urdf/*.xacro')),
        (os.path.join('share', package_name, 'rviz'), glob('rviz/*.rviz')),
    ],
    python_requires='>=3.10',
    install_requires=['setuptools', 'numpy'],
    extras_require={
        # The offline runner: scenario files, rosbag2 output and the article's figures;
        # numba compiles the solver kernels behind CoreXYDevice.run and BatchDevices.
        'offline': ['pyyaml', 'rosbags>=0.10', 'matplotlib', 'numba>=0.59'],
        # The compiled kernels alone (BatchDevices, CoreXYDevice.run at full speed).
        'batch': ['numba>=0.59'],
        # The peers the benchmarks compare against (bench/run_all.py).
        'bench': ['mujoco', 'matplotlib'],
        # corexy-sim sweep: Dask for the tasks, pyarrow for the Parquet results (the spec
        # is YAML, the heatmaps matplotlib, the chunks the compiled batch).
        'sweep': ['dask[distributed]', 'pyarrow', 'pyyaml', 'matplotlib', 'numba>=0.59'],
        # Identification (corexy-sim identify / excite): least squares, bags, the compiled
        # device for the many simulations of a fit.
        'identify': ['scipy', 'pyyaml', 'rosbags>=0.10', 'matplotlib', 'numba>=0.59'],
        'test': ['pytest', 'hypothesis', 'scipy', 'pyyaml', 'rosbags>=0.10', 'matplotlib',
                 'dask[distributed]', 'pyarrow', 'numba>=0.59',
                 'flake8', 'flake8-blind-except', 'flake8-builtins', 'flake8-class-newline',
                 'flake8-comprehensions', 'flake8-deprecated', 'flake8-docstrings',
                 'flake8-import-order', 'flake8-quotes', 'pydocstyle>=6.2'],
    },
    zip_safe=True,
    maintainer='corexy_sim developers',
    maintainer_email='dev@corexy-sim.invalid',
    description='A virtual CoreXY machine with dry friction and the coupled dead zone.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = corexy_sim.ros.node:main',
            'p_controller = corexy_sim.ros.p_controller:main',
            'corexy-sim = corexy_sim.cli:main',
        ],
    },
)
