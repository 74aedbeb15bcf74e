"""Run pytest under another OpenBLAS kernel than the one numpy picks here: a cheap stand-in
for another machine.

    .venv/bin/python scripts/other_openblas_kernel.py test/core test/sim

numpy's and scipy's OpenBLAS choose their kernels by CPU at start-up, and float results differ
in their last bits between kernels, so a stochastic plan can diverge from one CPU to the next.
``OPENBLAS_CORETYPE`` forces a kernel. This script asks threadpoolctl which kernel a plain run
uses (with the environment as it is, so a set ``OPENBLAS_CORETYPE`` counts), takes the first
of SkylakeX, Haswell, Sandybridge, Prescott that differs from it and that this CPU really runs
(a child interpreter must report it: OpenBLAS falls back to another kernel, or the CPU cannot
execute it, otherwise), says which, and runs ``python -m pytest -q ARGS`` under it. The exit
status is pytest's (5 when it collected nothing), or 3 when no other kernel runs here.
"""
from __future__ import annotations

import os
import subprocess
import sys

CANDIDATES = ('SkylakeX', 'Haswell', 'Sandybridge', 'Prescott')
_REPORT = ('from threadpoolctl import threadpool_info; import numpy, scipy.linalg; '
           "print(' '.join(sorted({i.get('architecture', '?') for i in threadpool_info() "
           "if i['internal_api'] == 'openblas'})))")


def kernels_in_use(coretype: str | None) -> str | None:
    """The OpenBLAS kernel(s) numpy and scipy use in a child interpreter with
    ``OPENBLAS_CORETYPE=coretype`` (None: the environment as it is), or None when the child
    fails (e.g. an illegal instruction)."""
    env = dict(os.environ)
    if coretype is not None:
        env['OPENBLAS_CORETYPE'] = coretype
    child = subprocess.run([sys.executable, '-c', _REPORT], env=env, capture_output=True,
                           text=True)
    return child.stdout.strip() if child.returncode == 0 and child.stdout.strip() else None


def main(argv: list[str]) -> int:
    own = kernels_in_use(None)
    if own is None:
        print('other_openblas_kernel: cannot tell which OpenBLAS kernel numpy uses here',
              file=sys.stderr)
        return 3
    for candidate in CANDIDATES:
        if candidate != own and kernels_in_use(candidate) == candidate:
            break
    else:
        print(f'other_openblas_kernel: no kernel other than {own} runs on this CPU',
              file=sys.stderr)
        return 3
    print(f'OpenBLAS: this machine uses {own}; running the tests again under '
          f'OPENBLAS_CORETYPE={candidate}', flush=True)
    env = dict(os.environ, OPENBLAS_CORETYPE=candidate)
    return subprocess.run([sys.executable, '-m', 'pytest', '-q', *argv], env=env).returncode


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
