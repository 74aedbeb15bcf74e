"""evaluate's noise sweep: one evaluation per (noise, flying pixels) level, one table; and the
Wilson interval its figures carry. A smoke run of the machinery, not the figures."""
import json

import pytest

from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.noise_sweep import level_folder, parse_numbers, wilson_interval


def test_the_wilson_interval_matches_its_textbook_values():
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_levels_are_comma_separated_non_negative_numbers():
    assert parse_numbers('0.001,0.003,0.001', '--noise', 0.0) == (0.001, 0.003)
    assert parse_numbers(None, '--noise', 0.001) == (0.001,)
    with pytest.raises(ValueError, match='--noise'):
        parse_numbers('0.001,loud', '--noise', 0.0)
    with pytest.raises(ValueError, match='non-negative'):
        parse_numbers('-0.001', '--noise', 0.0)


def test_a_sweep_runs_each_level_in_its_folder_and_tables_them_all(tmp_path, capsys, manifold):
    out = tmp_path / 'sweep'
    args = ['evaluate', '--objects', 'cylinder', '--runs', '1', '--radius', 'r2', '--methods',
            'hfts', '--max-rounds', '3', '--time-budget', '20', '--partial', '--table',
            '--noise', '0.001,0.004', '--flying-pixels', '0,0.5', '--out', str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert 'Stable % [95 % CI]' in printed and (out / 'sweep.md').read_text() in printed
    for noise in (0.001, 0.004):
        for flying in (0.0, 0.5):
            record, = [json.loads(line) for line in
                       (out / level_folder(noise, flying) / 'runs.jsonl').read_text()
                       .splitlines()]
            assert (record['noise'], record['flying_pixels']) == (noise, flying)
            # the planner measured the frame's noise and cleaned it
            assert f'depth noise {noise * 1000:.1f} mm' in record['depth']
            assert record['units'] > 3
            row = next(line for line in printed.splitlines()
                       if line.startswith(f'| {noise * 1000:g} mm | '
                                          f'{"off" if not flying else "0.5"} | cylinder'))
            stable = row.split('|')[7]  # e.g. ' 100 [21, 100] '
            assert stable.strip().endswith(']') and int(stable.split('[')[0]) in (0, 100)
    # one level alone is an ordinary evaluation; flying pixels need the table
    assert main(['evaluate', '--objects', 'cylinder', '--runs', '1', '--partial',
                 '--flying-pixels', '--out', str(tmp_path / 'plain')]) == 2
    assert 'add --table' in capsys.readouterr().err
