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
The one topic table and every copy derived from it agree (no ROS needed).

The copies: the recorder QoS file config/record_qos.yaml, the README's topics
table (docs/readme/node.md), the topic list of .ci/ros_tests.sh, the
MessageSet's per-step messages (checked against the rosbags Jazzy typestore)
and the offline bag's connections and offered QoS.  The node's publishers are
checked against the table under real ROS in test_sim_node.py.
"""

from contextlib import redirect_stdout
import io
import pathlib
import re

from corexy_sim.ros import topics
from corexy_sim.ros.topics import PER_STEP, PUBLISHED, TOPICS
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _print(*args):
    out = io.StringIO()
    with redirect_stdout(out):
        assert topics.main(list(args)) == 0
    return out.getvalue()


def test_names_are_unique_and_types_well_formed():
    names = [t.name for t in TOPICS]
    assert len(names) == len(set(names))
    for t in TOPICS:
        assert re.fullmatch(r'[a-z_]+/msg/[A-Z][A-Za-z0-9]+', t.msg_type), t
        assert t.direction in ('in', 'out'), t
        assert t.qos.reliability in ('reliable', 'best_effort'), t
        assert t.qos.depth >= 1, t
        assert not (t.direction == 'in' and t.per_step), t


def test_shipped_record_qos_file_is_the_generated_one():
    yaml = pytest.importorskip('yaml', reason='pyyaml reads the QoS file')
    path = ROOT / 'config' / 'record_qos.yaml'
    text = path.read_text(encoding='utf-8')
    assert text == topics.record_qos_yaml(), (
        'regenerate: python3 -m corexy_sim.ros.topics --record-qos > config/record_qos.yaml')
    # As rosbag2 reads it: every per-step output at the node's offered depth, under the
    # node's own names and under the names control.launch.py gives it (sim/joint_states).
    overrides = yaml.safe_load(text)
    expected = {topics.full_name(t.name): t for t in PUBLISHED if t.per_step}
    expected['/sim/joint_states'] = topics.BY_NAME['joint_states']
    assert set(overrides) == set(expected) and '/clock' in overrides
    for name, profile in overrides.items():
        qos = expected[name].qos
        assert profile == {'history': qos.history, 'depth': qos.depth,
                           'reliability': qos.reliability, 'durability': qos.durability}, name


def test_record_qos_for_a_namespace_names_every_topic_in_it():
    yaml = pytest.importorskip('yaml', reason='pyyaml reads the QoS file')
    root = yaml.safe_load(topics.record_qos_yaml())
    spaced = yaml.safe_load(topics.record_qos_yaml('/m1/'))
    assert spaced == {('/m1' + name if name != '/clock' else name): profile
                      for name, profile in root.items()}


def test_record_topics_under_the_stack_are_the_nodes_not_the_broadcasters():
    alone = topics.record_topics()
    stack = topics.record_topics('m1', stack=True)
    assert '/joint_states' in alone and '/joint_commands' in alone
    assert '/m1/sim/joint_states' in stack and '/m1/sim/joint_commands' in stack
    # joint_state_broadcaster's /m1/joint_states is not the node's: left out.
    assert '/m1/joint_states' not in stack
    per_step = {t.name for t in PER_STEP}
    assert {n for n in stack if n.startswith('/m1/') and n[4:] in per_step
            or n == '/m1/sim/joint_states'} == {
        topics.full_name(topics.topic_name(t, True), 'm1') for t in PER_STEP}
    assert '/diagnostics' in stack and '/clock' not in stack


def test_readme_topics_table_is_the_generated_one():
    text = (ROOT / 'docs' / 'readme' / 'node.md').read_text(encoding='utf-8')
    block = re.search(r'<!-- BEGIN table topics -->\n(.*?)<!-- END table topics -->', text,
                      re.S)
    assert block, 'docs/readme/node.md holds the generated topics table'
    assert block.group(1) == topics.markdown_table(), 'run python3 docs/readme/assemble.py'
    rows = [line for line in block.group(1).splitlines() if line.startswith('| `')]
    assert [re.match(r'\| `([^`]+)`', r).group(1) for r in rows] == [t.name for t in TOPICS]


def test_ci_script_takes_its_topic_list_from_the_table():
    script = (ROOT / '.ci' / 'ros_tests.sh').read_text(encoding='utf-8')
    assert 'corexy_sim.ros.topics --bag-topics' in script
    for t in PUBLISHED:
        assert topics.full_name(t.name) not in script, f'{t.name} spelled in ros_tests.sh'
    listed = _print('--bag-topics').split()
    assert listed == [topics.full_name(t.name) for t in PUBLISHED if t.per_step]
    assert _print('--bag-topics', '--namespace', 'xy')[:4] == '/xy/'


def test_full_name():
    assert topics.full_name('collar/pose') == '/collar/pose'
    assert topics.full_name('collar/pose', '/machine_1/') == '/machine_1/collar/pose'
    assert topics.full_name('/clock', 'machine_1') == '/clock'


def test_message_set_holds_a_message_of_each_per_step_topic():
    pytest.importorskip('rosbags', reason='rosbags has the Jazzy message definitions')
    from corexy_sim.ros.messages import MessageSet, rosbags_backend
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    messages = MessageSet(rosbags_backend(store))
    for t in PUBLISHED:
        if t.per_step:
            msg = getattr(messages, t.attribute)
            assert msg.__msgtype__ == t.msg_type, t.name
            store.serialize_cdr(msg, t.msg_type)  # a well-formed message of the type
    assert [name for name, _ in messages.per_step()] == [t.name for t in PER_STEP]


def test_bag_offers_each_topic_the_qos_of_the_table(tmp_path):
    pytest.importorskip('rosbags', reason='the bag writer needs rosbags')
    from corexy_sim.model.params import CoreXYParams
    from corexy_sim.offline.bag import BagRecorder
    from rosbags.rosbag2 import Reader
    with BagRecorder(str(tmp_path / 'bag'), CoreXYParams(), namespace='xy'):
        pass
    with Reader(tmp_path / 'bag') as reader:
        offered = {c.topic: (c.msgtype, c.ext.offered_qos_profiles[0])
                   for c in reader.connections}
    assert set(offered) == {topics.full_name(t.name, 'xy') for t in PUBLISHED}
    for t in PUBLISHED:
        msg_type, qos = offered[topics.full_name(t.name, 'xy')]
        assert msg_type == t.msg_type
        assert (qos.history.name, qos.depth, qos.reliability.name, qos.durability.name) == (
            t.qos.history.upper(), t.qos.depth, t.qos.reliability.upper(),
            t.qos.durability.upper()), t.name
