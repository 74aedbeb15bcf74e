"""A set of camera views round one object (``evaluate --views 8x2``), and the evaluation's
tables per view: one row per object and view, and per object the average over the views and
the worst view.

``AxE``: A azimuths 360/A degrees apart, starting at the tabletop's default azimuth (front
right, -51.3 degrees), times E elevations of the camera above the table, evenly from
:data:`LOW_ELEVATION_DEG` to :data:`HIGH_ELEVATION_DEG` (one elevation: the default 40). A
robot's head or wrist camera 0.6 m from a tabletop object looks down at it from about 25
degrees (a camera at shoulder height, the table's far side in view) to about 50 degrees (a
camera close above the table's edge); lower, the object hides the table behind it and the
depth rays graze the top; higher, little of the object's sides is seen.
"""
from __future__ import annotations

import csv
import os
import re

import numpy as np

from fingertip_grasp_ros.tools.intervals import percent_with_interval as _cell

#: The elevations (degrees above the table) a view set spreads over.
LOW_ELEVATION_DEG = 25.0
HIGH_ELEVATION_DEG = 50.0
#: At most this many azimuths or elevations (a typo such as 80x2 is refused, not run).
MOST = 36


def parse_view_set(text: str) -> tuple[int, int]:
    """``'8x2'`` as (azimuths, elevations); a ValueError that names the expected form."""
    match = re.fullmatch(r'\s*(\d+)\s*[xX]\s*(\d+)\s*', str(text))
    if not match:
        raise ValueError(f'--views is AZIMUTHSxELEVATIONS (e.g. 8x2), got {text!r}')
    azimuths, elevations = int(match[1]), int(match[2])
    if not (1 <= azimuths <= MOST and 1 <= elevations <= MOST):
        raise ValueError(f'--views takes 1 to {MOST} azimuths and elevations, got {text!r}')
    return azimuths, elevations


def view_set(text: str) -> list[tuple[float, float]]:
    """The views of ``'AxE'`` as (azimuth, elevation) pairs in degrees, elevation by elevation
    (low first), each round the object from the default azimuth; rounded to 0.1 degree, so
    that a record's view reads as the docs name it (218.7)."""
    from fingertip_grasp_ros.sim.tabletop import DEFAULT_AZIMUTH_DEG, DEFAULT_ELEVATION_DEG

    azimuths, elevations = parse_view_set(text)
    heights = ([DEFAULT_ELEVATION_DEG] if elevations == 1 else
               np.linspace(LOW_ELEVATION_DEG, HIGH_ELEVATION_DEG, elevations))
    return [(round(DEFAULT_AZIMUTH_DEG + 360.0 * k / azimuths, 1), round(float(height), 1))
            for height in heights for k in range(azimuths)]


def _share(group, key) -> tuple[int, int]:
    return int(sum(bool(r.get(key)) for r in group)), len(group)


def view_rows(records) -> list[dict]:
    """One row per object, radius, method and view (in the order the records name them):
    runs, median units, and the counts of stable, held and planned runs."""
    groups = {}
    for record in records:
        view = tuple(record['view']) if record.get('view') is not None else None
        key = (record['object'], record['radius'], record['method'], view)
        groups.setdefault(key, []).append(record)
    rows = []
    for (name, radius, method, view), group in groups.items():
        rows.append({'object': name, 'radius': radius, 'method': method, 'view': view,
                     'runs': len(group), 'units': int(np.median([r['units'] for r in group])),
                     'stable': _share(group, 'stable')[0], 'held': _share(group, 'held')[0],
                     'planned': _share(group, 'planned')[0]})
    return sorted(rows, key=lambda r: (r['object'], r['radius'], r['method'],
                                       r['view'] is None, r['view'] or ()))


def object_summaries(rows) -> list[dict]:
    """Per object, radius and method: the average over its views (all their runs; each view
    has the same n) and its worst view by Stable (then Held), with the counts."""
    summaries = {}
    for row in rows:
        summaries.setdefault((row['object'], row['radius'], row['method']), []).append(row)
    out = []
    for (name, radius, method), group in summaries.items():
        worst = min(group, key=lambda r: (r['stable'] / r['runs'], r['held'] / r['runs']))
        worst_held = min(group, key=lambda r: (r['held'] / r['runs'], r['stable'] / r['runs']))
        out.append({'object': name, 'radius': radius, 'method': method, 'views': len(group),
                    'runs': sum(r['runs'] for r in group),
                    'stable': sum(r['stable'] for r in group),
                    'held': sum(r['held'] for r in group), 'worst': worst,
                    'worst_held': worst_held})
    return out


def _view_name(view) -> str:
    return 'default' if view is None else f'{view[0]:g}°, {view[1]:g}°'


def markdown_tables(records) -> str:
    """The per-view table and the per-object table (average over the views, worst view, and
    over all objects), each percentage with its 95 % Wilson interval over its runs."""
    rows = view_rows(records)
    lines = ['| Object | r | method | view (azimuth, elevation) | #units | Stable % | Held % '
             '| planned % | runs |', '|' + '---|' * 9]
    for row in rows:
        n = row['runs']
        lines.append(f'| {row["object"]} | {row["radius"]} | {row["method"]} | '
                     f'{_view_name(row["view"])} | {row["units"]} | {_cell(row["stable"], n)} | '
                     f'{_cell(row["held"], n)} | {_cell(row["planned"], n)} | {n} |')
    lines += ['', '| Object | r | method | views | Stable %, all views | Held %, all views | '
              'worst view (Stable) | its Stable % | its Held % | worst view (Held) | its Held % '
              '| runs |', '|' + '---|' * 12]
    summaries = object_summaries(rows)
    for summary in summaries:
        n, worst, held = summary['runs'], summary['worst'], summary['worst_held']
        lines.append(
            f'| {summary["object"]} | {summary["radius"]} | {summary["method"]} | '
            f'{summary["views"]} | {_cell(summary["stable"], n)} | {_cell(summary["held"], n)} | '
            f'{_view_name(worst["view"])} | {_cell(worst["stable"], worst["runs"])} | '
            f'{_cell(worst["held"], worst["runs"])} | {_view_name(held["view"])} | '
            f'{_cell(held["held"], held["runs"])} | {n} |')
    for radius, method in sorted({(s['radius'], s['method']) for s in summaries}):
        chosen = [s for s in summaries if (s['radius'], s['method']) == (radius, method)]
        n = sum(s['runs'] for s in chosen)
        lines.append(f'| all ({len(chosen)}) | {radius} | {method} | '
                     f'{max(s["views"] for s in chosen)} | '
                     f'{_cell(sum(s["stable"] for s in chosen), n)} | '
                     f'{_cell(sum(s["held"] for s in chosen), n)} | | | | | | {n} |')
    return '\n'.join(lines) + '\n'


def write_view_tables(records, out_dir: str) -> None:
    """``views.md`` (:func:`markdown_tables`) and ``views.csv`` (one row per view, the bare
    counts) in ``out_dir``."""
    with open(os.path.join(out_dir, 'views.md'), 'w') as out:
        out.write(markdown_tables(records))
    fields = ['object', 'radius', 'method', 'azimuth', 'elevation', 'runs', 'units', 'stable',
              'held', 'planned']
    with open(os.path.join(out_dir, 'views.csv'), 'w', newline='') as out:
        writer = csv.DictWriter(out, fieldnames=fields)
        writer.writeheader()
        for row in view_rows(records):
            view = row['view'] or (None, None)
            writer.writerow({**{k: row[k] for k in fields if k in row},
                             'azimuth': view[0], 'elevation': view[1]})


def add_view_set_argument(parser) -> None:
    """``--views AxE`` on an argparse parser (a bad spec is a usage error)."""
    import argparse

    def checked(text):
        try:
            return '{}x{}'.format(*parse_view_set(text))
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None

    parser.add_argument('--views', type=checked, default=None, metavar='AxE',
                        help='with --partial: plan from each of A azimuths 360/A degrees apart '
                             f'(from the default) times E elevations ({LOW_ELEVATION_DEG:g} to '
                             f'{HIGH_ELEVATION_DEG:g} degrees; one: 40), e.g. 8x2; writes '
                             'views.md with a row per view and each object\'s worst view')
