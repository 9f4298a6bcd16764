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
Sweeps: families of runs over parameter grids and random draws, on Dask.

``spec`` reads and expands a sweep spec into a :class:`~corexy_sim.sweep.spec.Plan`;
``chunk`` runs a range of runs in one BatchDevices with the metrics computed in
place (the Dask task); ``store`` keeps the folder (spec.yaml, Parquet parts,
results.parquet) and resumes; ``report`` writes summary.md and the heatmaps;
``engine`` drives it all on a LocalCluster or a running scheduler.  The Dask
and pyarrow imports happen only when a sweep runs (the ``sweep`` extra).
"""

from corexy_sim.sweep.engine import run_sweep, SweepResult
from corexy_sim.sweep.spec import from_dict, load, Plan, SpecError

__all__ = ['from_dict', 'load', 'Plan', 'run_sweep', 'SpecError', 'SweepResult']
