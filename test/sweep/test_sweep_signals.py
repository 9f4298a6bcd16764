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
A terminating signal at each point of a sweep's end, sent by the process to itself.

results.parquet is the mark of a complete DIR: a signal before it is in place
leaves the parts for ``--resume`` (and no results file), one after it leaves DIR
whole, and the message says which.  CI once saw the race these tests pin: a
SIGINT swallowed while the cluster closed, the merge run anyway, then 'nothing
was written' printed beside a complete results.parquet.
"""

import os
import signal

from corexy_sim.cli import main
from corexy_sim.offline.output import terminate_on_signals, Terminated
from corexy_sim.sweep import from_dict, run_sweep, store
from corexy_sim.sweep.report import Summary
from helpers import signal_self
import pytest
from sweep_util import assert_same_bits, read, run_alone, SPEC

pytest.importorskip('pyarrow', reason='the sweep extra (pyarrow) is missing')


@pytest.fixture(scope='module')
def whole(tmp_path_factory):
    """Return (spec path, the uninterrupted results table)."""
    spec, results = run_alone(tmp_path_factory.mktemp('whole'), SPEC)
    return spec, read(results)


def _parts(out):
    return sorted(p.name for p in (out / 'parts').iterdir())


def _resumes_to(spec, out, table, capsys, to_run):
    capsys.readouterr()
    assert main(['sweep', spec, '--out', str(out), '--workers', '0', '--resume',
                 '--no-heatmaps']) == 0
    assert f'{to_run} to run' in capsys.readouterr().err
    assert_same_bits(table, read(out / 'results.parquet'))
    assert not (out / 'parts').exists()


def test_a_swallowed_signal_stops_at_the_next_chunk_and_never_merges(whole, tmp_path, capsys):
    spec, table = whole
    out = tmp_path / 'cut'
    dropped = []

    def log(msg):
        if '/24 runs' in msg and not dropped:
            try:
                signal_self(signal.SIGINT)
            except Terminated as e:   # as a finalizer would: printed and dropped
                dropped.append(e)

    with pytest.raises(Terminated):
        with terminate_on_signals():
            run_sweep(from_dict(SPEC), str(out), workers=0, chunk_size=4, log=log,
                      progress_every=0.0, heatmaps=False)
    assert len(dropped) == 1
    # Dropped after the first chunk, raised once the second was on disk.
    assert _parts(out) == [store.part_name(0, 4), store.part_name(4, 8)]
    assert sorted(os.listdir(out)) == ['parts', 'spec.yaml']
    _resumes_to(spec, out, table, capsys, 16)


def test_a_signal_while_the_summary_is_written_keeps_the_parts(whole, tmp_path, capsys,
                                                               monkeypatch):
    spec, table = whole
    out = tmp_path / 'cut'
    markdown = Summary.markdown

    def interrupted(self, *args):
        text = markdown(self, *args)
        signal_self(signal.SIGINT)
        return text

    monkeypatch.setattr(Summary, 'markdown', interrupted)
    assert main(['sweep', spec, '--out', str(out), '--workers', '0', '--chunk-size', '6',
                 '--no-heatmaps']) == 130
    err = capsys.readouterr().err
    assert '--resume' in err and 'complete' not in err, err
    assert err.count('corexy-sim sweep:') == 1, err   # one message, not one per handler
    # No results file, nor its temporary: the four parts wait for --resume.
    assert 'results.parquet' not in ' '.join(os.listdir(out))
    assert len(_parts(out)) == 4
    monkeypatch.setattr(Summary, 'markdown', markdown)
    _resumes_to(spec, out, table, capsys, 0)


def test_a_signal_during_the_commit_leaves_the_sweep_whole(whole, tmp_path, capsys,
                                                           monkeypatch):
    spec, table = whole
    out = tmp_path / 'cut'
    remove = store._remove_parts

    def interrupted(*args):
        signal_self(signal.SIGINT)   # held off until the parts are gone
        assert os.path.exists(out / 'results.parquet')
        remove(*args)

    monkeypatch.setattr(store, '_remove_parts', interrupted)
    assert main(['sweep', spec, '--out', str(out), '--workers', '0', '--no-heatmaps']) == 130
    err = capsys.readouterr().err
    assert err.endswith(f'terminated by SIGINT; the sweep was complete: {out} is whole\n'), err
    assert sorted(os.listdir(out)) == ['results.parquet', 'spec.yaml', 'summary.md']
    assert_same_bits(table, read(out / 'results.parquet'))
    assert main(['sweep', spec, '--out', str(out), '--workers', '0', '--resume']) == 0
    assert 'complete already' in capsys.readouterr().err
