"""The evaluation's summary: one row per object, radius and method from the runs' records,
and its Markdown and CSV tables (:mod:`~fingertip_grasp_ros.tools.evaluate` writes them).

In the Markdown table each percentage of a count is printed with its 95 % Wilson interval over
the n the row gives it (``row['counts']``): ``75 (53–89)`` is 15 of 20 runs, and a figure from
another machine reproduces it when it falls in 53–89 %. The CSV keeps the bare numbers, with
the runs column to compute intervals from."""
from __future__ import annotations

import csv
import os

import numpy as np

from fingertip_grasp_ros.tools.engines import mujoco_summary
from fingertip_grasp_ros.tools.intervals import wilson_interval


def _mean_std(values) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return '–'
    return f'{100 * np.mean(values):.0f} ± {100 * np.std(values):.0f} %'


def _mean_positive(values) -> float | None:
    values = [v for v in values if v]
    return float(np.mean(values)) if values else None


def _counts(group, passed) -> dict:
    """How many runs (or judged grasps) each percentage of a row is of: its n."""
    def judged(key):
        return sum(r.get(key) is not None for r in group)
    return {'stable_pct': len(group), 'held_pct': len(group), 'protocol_pct': len(group),
            'planned_pct': len(group), 'executed_stable_pct': len(passed),
            'held_mujoco_pct': judged('held_mujoco'),
            'protocol_mujoco_pct': judged('protocol_held_mujoco'),
            'engines_agree_pct': sum('held_mujoco' in r and 'held_reason' in r for r in group)}


def summarise(records, objects, radii, methods) -> list[dict]:
    """One row per object, radius and method: the table's columns (:data:`COLUMNS`), and under
    ``'counts'`` the n of each percentage."""
    rows = []
    for o in objects:
        for rn in radii:
            for m in methods:
                group = [r for r in records
                         if (r['object'], r['radius'], r['method']) == (o, rn, m)]
                if not group:
                    continue
                passed = [r for r in group if r['planned']]
                rows.append({
                    'object': o, 'radius': rn, 'method': m, 'runs': len(group),
                    'units': int(np.median([r['units'] for r in group])),
                    'stable_pct': 100 * np.mean([r['stable'] for r in group]),
                    'held_pct': 100 * np.mean([r.get('held', False) for r in group])
                    if any('held_reason' in r for r in group) or not passed else None,
                    'protocol_pct': (100 * np.mean([r.get('protocol_held', False)
                                                    for r in group])
                                     if any('protocol_held' in r for r in group) else None),
                    'planned_pct': 100 * len(passed) / len(group),
                    **mujoco_summary(group),
                    # the paper's reading of Stable %: of the grasps that were executed
                    'executed_stable_pct': (100 * np.mean([r['stable'] for r in passed])
                                            if passed else None),
                    'rounds': float(np.mean([r['rounds'] for r in passed])) if passed else None,
                    'time_per_round': float(np.mean([r['time_per_round'] for r in group])),
                    # per prepared cloud: noise-free scans are prepared once per worker
                    'prepare_time': _mean_positive([r.get('prepare_time') for r in group]),
                    'time_to_grasp': float(np.median([r['time'] for r in passed]))
                    if passed else None,
                    'evaluations_to_grasp': float(np.median([r['evaluations'] for r in passed]))
                    if passed else None,
                    # over every run, a run without a grasp counting as never reaching one: the
                    # successful runs alone favour a method that fails often (its successes are
                    # the easy runs)
                    'evaluations_all_runs': float(np.median(
                        [r['evaluations'] if r['planned'] else np.inf for r in group])),
                    'tolerance_1r': _mean_std([r.get('tolerance_1r') for r in passed]),
                    'tolerance_2r': _mean_std([r.get('tolerance_2r') for r in passed]),
                    'hand_in_table': int(sum(bool(r.get('hand_in_table')) for r in group)),
                    # of the executed grasps' contacts, the share on completed surface
                    'completed_contacts': (100 * (1 - np.mean(
                        [r.get('observed_contacts', 3) / 3 for r in passed])) if passed
                        else None),
                    'counts': _counts(group, passed),
                })
    return rows


COLUMNS = [('object', 'Object'), ('radius', 'r'), ('method', 'method'), ('units', '#units'),
           ('stable_pct', 'Stable %'), ('rounds', 'Rounds'), ('time_per_round', 'Time/Round'),
           ('held_pct', 'Held %'), ('protocol_pct', 'Held, DexGraspBench %'),
           ('held_mujoco_pct', 'Held, MuJoCo %'),
           ('protocol_mujoco_pct', 'DexGraspBench, MuJoCo %'),
           ('engines_agree_pct', 'engines agree %'),
           ('prepare_time', 'prepare'), ('runs', 'runs'),
           ('planned_pct', 'planned %'),
           ('executed_stable_pct', 'stable % of planned'), ('time_to_grasp', 'time to grasp'),
           ('evaluations_to_grasp', 'evaluations to grasp'),
           ('evaluations_all_runs', 'evaluations, all runs'), ('tolerance_1r', 'tolerance 1 r'),
           ('tolerance_2r', 'tolerance 2 r'), ('hand_in_table', 'hand in table'),
           ('completed_contacts', 'contacts on completed surface %')]


def percent_cell(value: float, n: int | None) -> str:
    """``'75 (53–89)'``: a percentage of ``n`` and its 95 % Wilson interval; the bare
    percentage when n is unknown (0 or None)."""
    if not n:
        return f'{value:.0f}'
    return f'{value:.0f} ({wilson_interval(round(value * n / 100), n).percent()})'


def _cell(key, value, n=None) -> str:
    if value is None:
        return '–'
    if key.endswith('_pct'):
        return percent_cell(value, n)
    if key == 'completed_contacts':  # a share of contacts, three to a grasp: not independent
        return f'{value:.0f}'
    if key in ('time_per_round', 'time_to_grasp', 'prepare_time'):
        return f'{value:.2f} s'
    if key == 'rounds':
        return f'{value:.2f}'
    if key == 'evaluations_all_runs' and not np.isfinite(value):
        return 'not reached'
    if key in ('evaluations_to_grasp', 'evaluations_all_runs'):
        return f'{value:.0f}'
    return str(value)


def markdown_table(rows) -> str:
    """The rows of :func:`summarise` as a Markdown table, each percentage with its 95 % Wilson
    interval."""
    lines = ['| ' + ' | '.join(title for _, title in COLUMNS) + ' |',
             '|' + '---|' * len(COLUMNS)]
    for row in rows:
        counts = row.get('counts', {})
        lines.append('| ' + ' | '.join(_cell(k, row[k], counts.get(k)) for k, _ in COLUMNS)
                     + ' |')
    return '\n'.join(lines) + '\n'


def write_tables(rows, out_dir: str) -> None:
    with open(os.path.join(out_dir, 'results.md'), 'w') as out:
        out.write(markdown_table(rows))
    with open(os.path.join(out_dir, 'results.csv'), 'w', newline='') as out:
        writer = csv.DictWriter(out, fieldnames=[k for k, _ in COLUMNS])
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row[k] for k, _ in COLUMNS})
