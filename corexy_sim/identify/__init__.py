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
Identification: fit the model's parameters to recorded runs of a machine.

:mod:`~corexy_sim.identify.recording` holds what a recording is once read (one
layout for rosbag2 folders and CSV files alike); :mod:`~corexy_sim.identify.fit`
fits (:func:`~corexy_sim.identify.fit.identify`), after
:mod:`~corexy_sim.identify.structure` has checked that the free set is
identifiable; :mod:`~corexy_sim.identify.excitation` designs the input to record
and :mod:`~corexy_sim.identify.report` writes the results.
"""
