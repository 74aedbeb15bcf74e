"""``evaluate --views AxE``: the views a set names, its tables, and a small real run on the
table that resumes view by view."""
import json

import numpy as np
import pytest

from fingertip_grasp_ros.sim.tabletop import DEFAULT_AZIMUTH_DEG, DEFAULT_ELEVATION_DEG
from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.view_sets import (
    markdown_tables, object_summaries, parse_view_set, view_rows, view_set)


def test_a_view_set_is_parsed_and_a_typo_refused():
    assert parse_view_set('8x2') == (8, 2)
    assert parse_view_set(' 4X1 ') == (4, 1)
    for bad in ('8', '8x', 'x2', '8x2x1', '-8x2', '0x2', '8x0', '80x2', 'eight'):
        with pytest.raises(ValueError, match='--views'):
            parse_view_set(bad)


def test_eight_by_two_is_eight_azimuths_45_degrees_apart_at_two_elevations():
    views = view_set('8x2')
    assert len(views) == 16 and len(set(views)) == 16
    azimuths = np.array([a for a, _ in views])
    elevations = np.array([e for _, e in views])
    assert set(elevations) == {25.0, 50.0}
    for height in (25.0, 50.0):
        ring = azimuths[elevations == height]
        assert ring[0] == pytest.approx(DEFAULT_AZIMUTH_DEG, abs=0.05)  # the default first
        np.testing.assert_allclose(np.diff(ring), 45.0, atol=0.11)
    # the views the tabletop section names are in the set, as the docs write them
    assert (218.7, 25.0) in views and (38.7, 50.0) in views
    # one elevation is the default camera's, and 4x1 the four views measured before
    assert view_set('4x1') == [(round(DEFAULT_AZIMUTH_DEG + 90 * k, 1), DEFAULT_ELEVATION_DEG)
                               for k in range(4)]


def _record(name, view, stable, held, units=100):
    return {'object': name, 'radius': 'r1', 'method': 'hfts', 'view': list(view),
            'stable': stable, 'held': held, 'planned': stable or held, 'units': units}


def test_the_tables_average_over_the_views_and_name_the_worst():
    records = ([_record('mug', (10.0, 25.0), True, True)] * 3
               + [_record('mug', (55.0, 25.0), True, False)] * 2
               + [_record('mug', (55.0, 25.0), False, False)]
               + [_record('duck', (10.0, 25.0), False, False)] * 3
               + [_record('duck', (55.0, 25.0), True, True)] * 3)
    rows = view_rows(records)
    assert [(r['object'], r['view'], r['runs'], r['stable'], r['held']) for r in rows] == [
        ('duck', (10.0, 25.0), 3, 0, 0), ('duck', (55.0, 25.0), 3, 3, 3),
        ('mug', (10.0, 25.0), 3, 3, 3), ('mug', (55.0, 25.0), 3, 2, 0)]
    duck, mug = object_summaries(rows)
    assert (mug['runs'], mug['stable'], mug['held']) == (6, 5, 3)
    assert mug['worst']['view'] == (55.0, 25.0) and duck['worst']['view'] == (10.0, 25.0)
    table = markdown_tables(records)
    # 5 of 6 over the views, with its Wilson interval; the worst view 2 of 3
    assert '| mug | r1 | hfts | 2 | 83 (44–97) | 50 (19–81) | 55°, 25° | 67 (21–94) |' in table
    assert '| all (2) | r1 | hfts | 2 | 67 (39–86) | 50 (25–75) |' in table


def test_a_two_view_set_runs_resumes_and_refuses_another_set(tmp_path, capsys, manifold):
    """The milk box on the table from two views, one run each: a record per view, the view
    tables, nothing run again on resume, and another set in the same folder refused."""
    out = tmp_path / 'views'
    args = ['evaluate', '--objects', 'milk_box', '--radius', 'r2', '--methods', 'hfts',
            '--runs', '1', '--max-rounds', '5', '--partial', '--table', '--views', '2x1',
            '--out', str(out)]
    assert main(args) == 0
    records = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    views = view_set('2x1')
    assert sorted(tuple(r['view']) for r in records) == sorted(views)
    assert all(r['views'] == '2x1' and r['table'] and r['partial'] for r in records)
    assert all(r['units'] > 3 for r in records)  # a table frame from each side shows the box
    table = (out / 'views.md').read_text()
    for azimuth, elevation in views:
        assert f'| milk_box | r2 | hfts | {azimuth:g}°, {elevation:g}° |' in table
    assert len((out / 'views.csv').read_text().splitlines()) == 3
    assert main(args) == 0  # resumed: every view done
    assert len((out / 'runs.jsonl').read_text().splitlines()) == 2
    capsys.readouterr()
    assert main(args[:-4] + ['--views', '4x1', '--out', str(out)]) == 2
    assert 'choose another --out' in capsys.readouterr().err
    assert len((out / 'runs.jsonl').read_text().splitlines()) == 2


def test_a_mistyped_view_set_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as stopped:
        main(['evaluate', '--objects', 'milk_box', '--partial', '--views', '8x'])
    assert stopped.value.code == 2 and 'AZIMUTHSxELEVATIONS' in capsys.readouterr().err


@pytest.mark.parametrize('extra, message', [
    (['--views', '2x1'], '--partial'),                      # a view set without --partial
    (['--views', '2x1', '--partial', '--view', '90,30'], 'drop --view'),
])
def test_a_bad_view_set_is_refused_before_any_run(tmp_path, capsys, extra, message):
    out = tmp_path / 'never'
    assert main(['evaluate', '--objects', 'milk_box', '--radius', 'r2', '--methods', 'hfts',
                 '--runs', '1', '--out', str(out)] + extra) == 2
    assert message in capsys.readouterr().err
    assert not (out / 'runs.jsonl').exists() or not (out / 'runs.jsonl').read_text()
