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


"""The bag writer's shipped Jazzy message definitions against rosbags' own Jazzy store."""

import pathlib

from corexy_sim.offline import jazzy_types, run_to_folder, scenario
from corexy_sim.ros.topics import full_name, PUBLISHED
import pytest

typesys = pytest.importorskip('rosbags.typesys', reason='rosbags writes and reads the bags')
FULL = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)


def test_the_shipped_file_is_what_rosbags_jazzy_store_generates():
    # Regenerated from the installed rosbags, the module is the same text: a rosbags
    # that changes a definition fails here (regenerate: python3 -m ...jazzy_types).
    text = pathlib.Path(jazzy_types.__file__).read_text(encoding='utf-8')
    assert jazzy_types.generate() == text


def test_every_type_has_jazzys_definition_and_hash():
    small = jazzy_types.jazzy_typestore()
    assert set(small.fielddefs) == set(jazzy_types.FIELDDEFS)
    assert {t.msg_type for t in PUBLISHED} <= set(small.fielddefs)
    for name in jazzy_types.FIELDDEFS:
        assert small.generate_msgdef(name, ros_version=2) == FULL.generate_msgdef(
            name, ros_version=2), name
        assert small.hash_rihs01(name) == FULL.hash_rihs01(name), name


def test_a_written_bag_carries_jazzys_definitions(tmp_path):
    from rosbags.rosbag2 import Reader
    scen = scenario.from_dict({'duration': 1.1, 'input': {
        'circle': {'amplitude': 3.0, 'frequency': 0.5, 'phase': 0.0}}})
    run_to_folder.run_to_folder(scen, str(tmp_path / 'out'), bag=True)
    seen = set()
    with Reader(tmp_path / 'out' / 'bag') as reader:
        for conn in reader.connections:
            assert conn.msgdef.data == FULL.generate_msgdef(conn.msgtype, ros_version=2)[0]
            assert conn.digest == FULL.hash_rihs01(conn.msgtype)
        for conn, _, raw in reader.messages():
            if conn.topic not in seen:
                # Every topic's messages read back with rosbags' own Jazzy store.
                assert type(FULL.deserialize_cdr(raw, conn.msgtype)).__msgtype__ == conn.msgtype
                seen.add(conn.topic)
    assert seen == {full_name(t.name, '') for t in PUBLISHED}
