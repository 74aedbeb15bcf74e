"""The evaluation across depth-sensor noise: the same runs at several noise levels, with flying
pixels off and on, one row per level, object and radius.

``fingertip-grasp evaluate --noise 0.001,0.002,0.003,0.005 --flying-pixels 0,0.5 ...`` runs
:func:`~fingertip_grasp_ros.tools.evaluate.evaluate` once per (noise, flying-pixel share) into
its own folder under ``--out`` (``noise_3mm``, ``noise_3mm_flying_0.5``: each resumable on its
own) and prints one table of them all, each Stable and Held with its 95 % Wilson interval, and
one pooled row per level over the objects.
"""
from __future__ import annotations

import math
import os

import numpy as np

#: The flying-pixel share ``--flying-pixels`` takes when given without a value.
DEFAULT_FLYING_SHARE = 0.5


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval (95 % by default) of a success share, as (low, high) in
    [0, 1]; (0, 1) for no trials."""
    if trials <= 0:
        return 0.0, 1.0
    share = successes / trials
    centre = (share + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(share * (1 - share) / trials + z * z / (4 * trials * trials)) / (
        1 + z * z / trials)
    return max(centre - half, 0.0), min(centre + half, 1.0)


def parse_numbers(text, name: str, default: float) -> tuple[float, ...]:
    """Comma-separated non-negative numbers (``--noise``, ``--flying-pixels``); ``default``
    alone for None.

    Raises
    ------
    ValueError
        Naming the option, for anything that is not a finite number >= 0.
    """
    if text is None:
        return (default,)
    values = []
    for part in str(text).split(','):
        try:
            value = float(part)
        except ValueError:
            raise ValueError(f'{name} takes comma-separated numbers, got {part!r}') from None
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f'{name} values must be non-negative numbers, got {part!r}')
        values.append(value)
    return tuple(dict.fromkeys(values))


def add_arguments(parser) -> None:
    """``evaluate``'s ``--noise`` (one level or a sweep) and ``--flying-pixels``."""
    parser.add_argument('--noise', default=None, metavar='SIGMA[,SIGMA...]',
                        help='depth noise (m) along the rays (default 0, 0.001 on a --table); '
                             'several: a noise sweep, one table of every level')
    parser.add_argument('--flying-pixels', default=None, nargs='?',
                        const=str(DEFAULT_FLYING_SHARE), metavar='SHARE[,SHARE...]',
                        help='with --table: share of the pixels beside a depth edge that fly '
                             f'(alone: {DEFAULT_FLYING_SHARE:g}); several, e.g. 0,0.5: swept '
                             'with --noise')


def levels_from_args(args) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The noise levels (m) and flying-pixel shares asked for (defaults: 1 mm on a table,
    else 0; no flying pixels)."""
    levels = parse_numbers(args.noise, '--noise', 0.001 if args.table else 0.0)
    return levels, parse_numbers(args.flying_pixels, '--flying-pixels', 0.0)


def level_folder(noise: float, flying: float) -> str:
    """The sub-folder of one level's runs, e.g. ``noise_3mm`` or ``noise_5mm_flying_0.5``."""
    return f'noise_{noise * 1000:g}mm' + (f'_flying_{flying:g}' if flying else '')


def sweep(objects, radii, runs: int, out_dir: str, *, levels, shares=(0.0,),
          progress_for=lambda noise, flying: None, **options) -> list[dict]:
    """Evaluate at every noise level in ``levels`` (m) and flying-pixel share in ``shares``.

    Other keywords are :func:`~fingertip_grasp_ros.tools.evaluate.evaluate`'s.
    ``progress_for(noise, flying)`` gives each level's progress callback (or None).

    Returns
    -------
    list of dict
        The evaluation's summary rows, each with ``noise`` (m), ``flying_pixels`` and the
        stable and held counts.
    """
    from fingertip_grasp_ros.tools import evaluate, jsonl_records

    rows = []
    for noise in levels:
        for flying in shares:
            folder = os.path.join(out_dir, level_folder(noise, flying))
            progress = progress_for(noise, flying)
            level = evaluate.evaluate(objects, radii, runs, folder, noise=noise,
                                      flying_pixels=flying,
                                      **({'progress': progress} if progress else {}),
                                      **options)
            records = jsonl_records.read_records(os.path.join(folder, 'runs.jsonl'))
            for row in level:
                group = [r for r in records if (r['object'], r['radius'], r['method'])
                         == (row['object'], row['radius'], row['method'])]
                rows.append(dict(row, noise=noise, flying_pixels=flying,
                                 stable=sum(bool(r['stable']) for r in group),
                                 held=sum(bool(r.get('held')) for r in group)))
    return rows


def _share(successes: int, trials: int) -> str:
    low, high = wilson_interval(successes, trials)
    return f'{100 * successes / max(trials, 1):.0f} [{100 * low:.0f}, {100 * high:.0f}]'


def sweep_table(rows) -> str:
    """A Markdown table of :func:`sweep`'s rows: per level the objects, then all pooled."""
    lines = ['| noise | flying pixels | object | r | method | #units | Stable % [95 % CI] '
             '| Held % [95 % CI] | planned % | prepare | runs |', '|' + '---|' * 11]
    levels = list(dict.fromkeys((r['noise'], r['flying_pixels']) for r in rows))
    for noise, flying in levels:
        group = [r for r in rows if (r['noise'], r['flying_pixels']) == (noise, flying)]
        label = (f'{noise * 1000:g} mm', f'{flying:g}' if flying else 'off')
        for r in group:
            prepare = '–' if r['prepare_time'] is None else f'{r["prepare_time"]:.2f} s'
            lines.append(f'| {label[0]} | {label[1]} | {r["object"]} | {r["radius"]} | '
                         f'{r["method"]} | {r["units"]} | {_share(r["stable"], r["runs"])} | '
                         f'{_share(r["held"], r["runs"])} | {r["planned_pct"]:.0f} | '
                         f'{prepare} | {r["runs"]} |')
        if len(group) > 1:
            runs = sum(r['runs'] for r in group)
            lines.append(
                f'| {label[0]} | {label[1]} | **all** | | | '
                f'{int(np.median([r["units"] for r in group]))} | '
                f'**{_share(sum(r["stable"] for r in group), runs)}** | '
                f'{_share(sum(r["held"] for r in group), runs)} | '
                f'{np.mean([r["planned_pct"] for r in group]):.0f} | | {runs} |')
    return '\n'.join(lines) + '\n'


def print_sweep(objects, radii, runs: int, out_dir: str, levels, shares, options) -> int:
    """Run :func:`sweep`, print its table and write it to ``out_dir/sweep.md``; exit code 0."""
    from fingertip_grasp_ros.tools.progress import ProgressBar

    rows = sweep(objects, radii, runs, out_dir, levels=levels, shares=shares,
                 progress_for=lambda noise, flying: ProgressBar(
                     f'noise {noise * 1000:g} mm' + (f', flying {flying:g}' if flying else '')),
                 **options)
    table = sweep_table(rows)
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, 'sweep.md'), 'w') as out:
        out.write(table)
    print(table, end='')
    print(f'table: {os.path.join(out_dir, "sweep.md")}; runs: one folder per level under '
          f'{out_dir}')
    return 0
