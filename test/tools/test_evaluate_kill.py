"""``evaluate`` killed with SIGKILL keeps every run it recorded and, run again with the same
command, does only the runs that are missing: no duplicates, nothing lost."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

COMMAND = str(Path(sys.executable).with_name('fingertip-grasp'))
RUNS = 4


def records_of(path: Path) -> list:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().split('\n')[:-1]]


def key(record) -> tuple:
    return record['object'], record['radius'], record['method'], record['run']


def test_evaluate_resumes_after_sigkill_without_duplicates(tmp_path, manifold):
    out = tmp_path / 'evaluation'
    command = [COMMAND, 'evaluate', '--objects', 'milk_box', '--runs', str(RUNS), '--radius',
               'r2', '--methods', 'hfts', '--max-rounds', '5', '--out', str(out)]
    runs = out / 'runs.jsonl'
    first = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True, env=dict(os.environ))
    try:
        while not records_of(runs) and first.poll() is None:  # until one run is recorded
            time.sleep(0.05)
        assert first.poll() is None, first.communicate()[1][-3000:]
        first.send_signal(signal.SIGKILL)
        first.wait(60)
    finally:
        if first.poll() is None:
            first.kill()
    kept = records_of(runs)
    assert 1 <= len(kept) < RUNS
    again = subprocess.run(command, capture_output=True, text=True, timeout=1200,
                           env=dict(os.environ))
    assert again.returncode == 0, again.stderr[-3000:]
    records = records_of(runs)
    assert sorted(key(r) for r in records) == [('milk_box', 'r2', 'hfts', k)
                                               for k in range(RUNS)]
    assert records[:len(kept)] == kept  # what the killed run wrote is kept as it was
