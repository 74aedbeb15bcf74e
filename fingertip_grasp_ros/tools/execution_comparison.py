"""The hand trajectory against the joint states, on the same grasps (``evaluate --execute
trajectory``).

With ``--execute trajectory`` every planned grasp gets two hold tests: the hand closing by
playing the grasp's trajectory as a controller plays it (``held``), and the finger drive's
own closing onto the joint-state grasp (``held_joints``). The table pairs them per object:
how many grasps each held, with 95 % Wilson intervals, and the discordant grasps (held one
way only), which are what tells the two apart on so few grasps.
"""
from __future__ import annotations

import os

from fingertip_grasp_ros.tools.intervals import percent_with_interval


def paired_holds(records) -> list[dict]:
    """One row per object and one for all: of the grasps with both verdicts, how many held
    each way and how many held one way only."""
    paired = [r for r in records if r.get('held_joints') is not None and 'held' in r]
    rows = []
    names = sorted({r['object'] for r in paired})
    for name, group in [(n, [r for r in paired if r['object'] == n]) for n in names] + [
            ('all', paired)]:
        if group:
            rows.append({'object': name, 'grasps': len(group),
                         'trajectory': sum(r['held'] for r in group),
                         'joints': sum(r['held_joints'] for r in group),
                         'only_trajectory': sum(r['held'] and not r['held_joints']
                                                for r in group),
                         'only_joints': sum(r['held_joints'] and not r['held'] for r in group)})
    return rows


def paired_table(rows) -> str:
    """The rows of :func:`paired_holds` as Markdown."""
    lines = ['| Object | grasps | Held % trajectory | Held % joints | held by the trajectory '
             'only | held by the joints only |', '|---|---|---|---|---|---|']
    for row in rows:
        n = row['grasps']
        lines.append(f'| {row["object"]} | {n} | {percent_with_interval(row["trajectory"], n)} '
                     f'| {percent_with_interval(row["joints"], n)} | {row["only_trajectory"]} '
                     f'| {row["only_joints"]} |')
    return '\n'.join(lines) + '\n'


def write_paired_table(records, out_dir: str) -> str | None:
    """Write ``execution.md`` (the paired table) into ``out_dir``; its path, or None when no
    record has both verdicts."""
    rows = paired_holds(records)
    if not rows:
        return None
    path = os.path.join(out_dir, 'execution.md')
    with open(path, 'w') as out:
        out.write(paired_table(rows))
    return path
