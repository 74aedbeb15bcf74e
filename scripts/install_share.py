"""Install the package's data files (setup.py ``data_files``: the ament index marker,
package.xml, urdf/, msg_docs/, config/) under a prefix's ``share/``, as a non-editable
``pip install`` or ``colcon build`` does.

An editable install (``pip install -e .``, what ``make`` does) installs no data files, so
without this step the venv has no ``share/fingertip_grasp_ros/config/``. Run by ``make`` after
the editable install; by default into this Python's prefix (the venv).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def data_files() -> list:
    """setup.py's ``data_files``: (target folder, [source files]) pairs, read without building."""
    from distutils.core import run_setup  # setuptools' copy of distutils

    here = os.getcwd()
    os.chdir(ROOT)  # setup.py globs relative to its folder
    try:
        return run_setup('setup.py', stop_after='config').data_files
    finally:
        os.chdir(here)


def install(prefix: Path) -> list:
    """Copy every data file under ``prefix``; returns the installed paths."""
    installed = []
    for folder, sources in data_files():
        target = prefix / folder
        target.mkdir(parents=True, exist_ok=True)
        for source in sources:
            installed.append(Path(shutil.copy2(ROOT / source, target)))
    return installed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--prefix', type=Path, default=Path(sys.prefix),
                        help='the install prefix (default: this Python\'s, the venv)')
    args = parser.parse_args(argv)
    installed = install(args.prefix)
    print(f'installed {len(installed)} data files under {args.prefix / "share"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
