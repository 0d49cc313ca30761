"""A recorder killed with SIGKILL: the bag is unreadable until `bag repair`, which loses at
most the chunk the recorder still held in memory and says so."""

from __future__ import annotations

import json
import signal

import pytest

from .helpers import StatusWatcher, loadgen_result, run_cli, start_matched_loadgen, start_recorder

TIMEOUT = 120.0


def record_then_kill(ros_env, tmp_path, loadgen_args, rec_params, wait_flushed: bool):
    out = tmp_path / 'bag'
    watcher = StatusWatcher()
    rec = start_recorder(ros_env, tmp_path, out, rec_params)
    gen = None
    try:
        gen = start_matched_loadgen(ros_env, tmp_path, watcher, rec, loadgen_args)
        assert gen.wait(TIMEOUT) == 0, gen.text()[-3000:]
        res = loadgen_result(gen)
        want = {'/' + t: n for t, n in res['published'].items()}

        def done():
            c = watcher.counts()
            ok = all(c.get(t, 0) >= n for t, n in want.items())
            return ok and (not wait_flushed or watcher.last.get('pending_bytes') == '0')

        assert watcher.spin_until(done, TIMEOUT, [rec]), f'{watcher.last}\n{rec.text()[-3000:]}'
        rec.signal(signal.SIGKILL)
        assert rec.wait(30) == -signal.SIGKILL
        return out, res
    finally:
        watcher.close()
        for p in (gen, rec):
            if p is not None:
                p.kill()


def test_sigkill_then_repair_recovers_every_flushed_message(ros_env, in_process_ros, tmp_path):
    from mcap.reader import make_reader

    from vtol_tracking.bag.read import BagReadError, read_bag

    bag, res = record_then_kill(
        ros_env,
        tmp_path,
        [
            '--rate',
            '100',
            '--count',
            '60',
            '--content',
            'template',
            '--topics',
            'pose,imu,cmd/wrench',
        ],
        {'flush_interval': 0.2},
        wait_flushed=True,
    )
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(BagReadError, match='bag repair'):
        read_bag(bag)
    p = run_cli('bag', 'repair', str(bag), '--json')
    assert p.returncode == 0, p.stderr
    rep = json.loads(p.stdout)
    assert rep['changed'] and not rep['was_finalized']
    assert rep['messages'] == 180 and rep['per_topic'] == {
        '/pose': 60,
        '/imu': 60,
        '/cmd/wrench': 60,
    }
    d = read_bag(bag)
    assert {t: len(s) for t, s in d.series.items()} == {'/pose': 60, '/imu': 60, '/cmd/wrench': 60}
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        assert make_reader(f, validate_crcs=True).get_summary().statistics.message_count == 180
    text = run_cli('bag', 'repair', str(bag))
    assert text.returncode == 0 and 'nothing to repair' in text.stdout


def test_sigkill_loses_at_most_the_pending_chunk(ros_env, in_process_ros, tmp_path):
    """Chunks close by size only (no time flush): the killed recorder held the last partial one."""
    from vtol_tracking.bag.read import read_bag

    chunk = 4096
    bag, res = record_then_kill(
        ros_env,
        tmp_path,
        ['--rate', '200', '--count', '300', '--content', 'template', '--topics', 'pose'],
        {'flush_interval': 3600.0, 'chunk_size': chunk, 'compression': 'none'},
        wait_flushed=False,
    )
    p = run_cli('bag', 'repair', str(bag))
    assert p.returncode == 0, p.stderr
    assert 'pending chunk' in p.stdout  # the report says what could not come back
    pose = read_bag(bag).series['/pose']
    n = len(pose)
    per_msg = 31 + 84  # MCAP message record + PoseStamped CDR ('world' frame)
    assert 0 < n < 300  # the pending chunk (~12 messages here) is gone
    assert 300 - n <= chunk // per_msg + 1  # at most one chunk's worth is missing
    k = (pose.t * 1e9 - res['start_ns']).round().astype(int) // res['period_ns']
    assert list(k) == list(range(n))  # what survives is the beginning, without holes
