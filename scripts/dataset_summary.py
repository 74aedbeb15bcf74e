"""The Markdown table of a grasp dataset folder (``fingertip-grasp dataset --out OUT``), as in
docs/results.md: per object and in totals (built-ins, irregular, all) with 95 % Wilson
intervals.

    .venv/bin/python scripts/dataset_summary.py OUT [--objects objects.txt]

Each row: grasps judged; Stable; Held and DexGraspBench's protocol in each engine the files
hold (``held_<engine>``, ``protocol_held_<engine>``); how often the engines agree on the same
grasp; wall seconds per grasp to plan and to judge. With ``--objects``, the objects of the
list without a file yet are counted and named at the end.
"""
from __future__ import annotations

import argparse
import os

from fingertip_grasp_ros.sim.objects import BUILTIN_OBJECTS
from fingertip_grasp_ros.tools.dataset import (
    SUFFIX, object_label, read_object_file, resolve_objects)
from fingertip_grasp_ros.tools.engines import ENGINES
from fingertip_grasp_ros.tools.intervals import wilson_interval


def _count(rows, column) -> tuple[int, int]:
    values = [r[column] for r in rows if r.get(column) is not None]
    return sum(bool(v) for v in values), len(values)


def _agree(rows, prefix) -> tuple[int, int]:
    both = [r for r in rows if all(r.get(f'{prefix}_{e}') is not None for e in ENGINES)]
    return sum(r[f'{prefix}_{ENGINES[0]}'] == r[f'{prefix}_{ENGINES[1]}'] for r in both), len(both)


def _fraction(count, total: bool) -> str:
    successes, n = count
    if not n:
        return '–'
    if not total:
        return f'{successes}/{n}'
    interval = wilson_interval(successes, n)
    return f'{100 * successes / n:.0f} % [{100 * interval.low:.0f}, {100 * interval.high:.0f}]'


def _row(label: str, rows: list, total: bool = False) -> str:
    cells = [label, str(len(rows)), _fraction(_count(rows, 'stable'), total)]
    for prefix in ('held', 'protocol_held'):
        cells += [_fraction(_count(rows, f'{prefix}_{e}'), total) for e in ENGINES]
    cells += [_fraction(_agree(rows, 'held'), total), _fraction(_agree(rows, 'protocol_held'),
                                                                total)]
    for column in ('plan_time', 'judge_time'):
        cells.append(f'{sum(r[column] for r in rows) / len(rows):.1f}' if rows else '–')
    return '| ' + ' | '.join(cells) + ' |'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('out')
    parser.add_argument('--objects', help='the list the run was given (names the missing)')
    args = parser.parse_args()
    names = sorted(f[:-len(SUFFIX)] for f in os.listdir(args.out) if f.endswith(SUFFIX))
    if args.objects:
        order = [object_label(n) for n in resolve_objects(args.objects)]
        missing = [n for n in order if n not in names]
        names = [n for n in order if n in names]
    print('| object | grasps | Stable | Held, pybullet | Held, MuJoCo | protocol, pybullet | '
          'protocol, MuJoCo | Held agree | protocol agree | plan s/grasp | judge s/grasp |')
    print('|---' * 11 + '|')
    groups = {'built-ins': [], 'irregular': [], 'all': []}
    for name in names:
        rows, metadata = read_object_file(os.path.join(args.out, name + SUFFIX))
        if rows:
            print(_row(name, rows))
        else:
            print(f'| {name} | 0: {metadata.get("plan_reason") or "no grasp"} |' + ' – |' * 9)
        groups['built-ins' if name in BUILTIN_OBJECTS else 'irregular'].extend(rows)
        groups['all'].extend(rows)
    for label, rows in groups.items():
        print(_row(f'**{label}**', rows, total=True))
    objects = {label: sum(1 for n in names if (n in BUILTIN_OBJECTS) == (label == 'built-ins'))
               for label in ('built-ins', 'irregular')}
    print(f'\n{len(names)} objects ({objects["built-ins"]} built-ins, '
          f'{objects["irregular"]} irregular), {len(groups["all"])} grasps.')
    if args.objects and missing:
        print(f'Not yet done ({len(missing)}): {", ".join(missing)}')


if __name__ == '__main__':
    main()
