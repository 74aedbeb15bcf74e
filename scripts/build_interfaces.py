"""Build the interface packages under interfaces/ with rosidl and install them into the venv.

    .venv/bin/python scripts/build_interfaces.py [--packages moveit_msgs ...]

`make` runs this after installing the pinned wheels (requirements-interfaces.txt holds the
build-time ones), and again whenever a .msg, .srv, .action, CMakeLists.txt or package.xml
under interfaces/ changes. Steps:

1. The ROS 2 wheels' ``*__rosidl_generator_pyExport.cmake`` files name the wheel build host's
   Python and NumPy include directories; they are rewritten to this interpreter's
   (``sysconfig.get_paths()['include']``, ``numpy.get_include()``). Idempotent, and needed
   again after any reinstall of those wheels, which is why it runs on every build.
2. Each package is configured with plain CMake (Ninja when it is installed, Unix Makefiles
   otherwise) with the venv as ``CMAKE_PREFIX_PATH`` and ``CMAKE_INSTALL_PREFIX``, built and
   installed. Build trees stay in build/interfaces/ so a changed .msg rebuilds incrementally.
3. A fresh interpreter imports the generated Python types, with no environment variables set:
   the wheels' start-up hook finds the libraries in <venv>/lib.

tf2_msgs and moveit_msgs are built here only: in a ROS workspace the installed ones must be
used (their COLCON_IGNORE keeps colcon away from them).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Built in this order (none depends on another).
PACKAGES = ('tf2_msgs', 'moveit_msgs', 'fingertip_grasp_interfaces')
#: What the build must make importable, per package.
IMPORT_CHECK = {
    'tf2_msgs': 'import tf2_msgs.msg',
    'moveit_msgs': 'import moveit_msgs.msg',
    'fingertip_grasp_interfaces': 'import fingertip_grasp_interfaces.msg, '
                                  'fingertip_grasp_interfaces.srv, '
                                  'fingertip_grasp_interfaces.action',
}
_PYTHON_INCLUDE = re.compile(r'.*/include/python3\.\d+$')
_NUMPY_INCLUDE = re.compile(r'.*/numpy/(_core|core)/include$')
_INCLUDE_PROPERTY = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES ")([^"]*)(")')


def fix_python_include_paths(prefix: Path) -> int:
    """Point the wheels' rosidl_generator_py CMake exports at this interpreter's headers.

    Parameters
    ----------
    prefix : Path
        The venv (the wheels install their ``share/`` into it).

    Returns
    -------
    int
        How many files were rewritten (0 when all were already right).
    """
    import numpy
    python_include = sysconfig.get_paths()['include']
    numpy_include = numpy.get_include()

    def rewrite(entry: str) -> str:
        if _PYTHON_INCLUDE.match(entry):
            return python_include
        if _NUMPY_INCLUDE.match(entry):
            return numpy_include
        return entry

    def replace(match: re.Match) -> str:
        entries = [rewrite(entry) for entry in match.group(2).split(';')]
        return match.group(1) + ';'.join(entries) + match.group(3)

    changed = 0
    for path in sorted((prefix / 'share').glob('*/cmake/*__rosidl_generator_pyExport.cmake')):
        text = path.read_text()
        fixed = _INCLUDE_PROPERTY.sub(replace, text)
        if fixed != text:
            path.write_text(fixed)
            changed += 1
    return changed


def check_python_headers() -> None:
    """rosidl_generator_py compiles a C extension: it needs Python.h for this interpreter."""
    include = Path(sysconfig.get_paths()['include'])
    if not (include / 'Python.h').is_file():
        version = f'{sys.version_info.major}.{sys.version_info.minor}'
        raise SystemExit(f'build_interfaces: {include}/Python.h is missing; install the Python '
                         f'headers for {sys.executable} (Debian: apt-get install '
                         f'python{version}-dev) and run make again')


def cmake_generator() -> str:
    return 'Ninja' if shutil.which('ninja') else 'Unix Makefiles'


def cached(build: Path, key: str) -> str | None:
    """A value of build/CMakeCache.txt, or None."""
    cache = build / 'CMakeCache.txt'
    if not cache.is_file():
        return None
    for line in cache.read_text(errors='replace').splitlines():
        name, _, value = line.partition('=')
        if name.split(':')[0] == key:
            return value
    return None


def build_environment(prefix: Path) -> dict:
    """This venv only: a sourced ROS installation must not leak into the venv's build."""
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = str(prefix)
    env['CMAKE_PREFIX_PATH'] = str(prefix)
    env['PATH'] = os.pathsep.join([str(prefix / 'bin'), env.get('PATH', '')])
    env.pop('PYTHONPATH', None)
    return env


def run(command: list, env: dict, log) -> None:
    log.write('$ ' + ' '.join(command) + '\n')
    log.flush()
    result = subprocess.run(command, env=env, stdout=log, stderr=subprocess.STDOUT)
    if result.returncode != 0:
        raise subprocess.CalledProcessError(result.returncode, command)


def build_package(name: str, prefix: Path, build_base: Path, jobs: int, env: dict) -> dict:
    """Configure, build and install one package; returns the seconds each step took."""
    source = ROOT / 'interfaces' / name
    build = build_base / name
    python = Path(sys.executable)
    generator = cmake_generator()
    # A tree configured for another generator, prefix or interpreter cannot be reused.
    if build.exists() and (cached(build, 'CMAKE_GENERATOR') != generator
                           or cached(build, 'CMAKE_INSTALL_PREFIX') != str(prefix)
                           or cached(build, 'Python3_EXECUTABLE') != str(python)):
        shutil.rmtree(build)
    build.mkdir(parents=True, exist_ok=True)
    steps = {
        'configure': ['cmake', '-S', str(source), '-B', str(build), '-G', generator,
                      f'-DCMAKE_PREFIX_PATH={prefix}', f'-DCMAKE_INSTALL_PREFIX={prefix}',
                      f'-DPython3_EXECUTABLE={python}', '-DBUILD_TESTING=OFF'],
        'build': ['cmake', '--build', str(build), '--parallel', str(jobs)],
        'install': ['cmake', '--install', str(build)],
    }
    seconds = {}
    log_path = build / 'build.log'
    with open(log_path, 'w') as log:
        for step, command in steps.items():
            started = time.perf_counter()
            try:
                run(command, env, log)
            except subprocess.CalledProcessError as error:
                tail = log_path.read_text(errors='replace').splitlines()[-40:]
                raise SystemExit(f'build_interfaces: {name}: {step} failed (exit '
                                 f'{error.returncode}); last lines of {log_path}:\n'
                                 + '\n'.join(tail)) from None
            seconds[step] = time.perf_counter() - started
    return seconds


def check_imports(prefix: Path, packages) -> None:
    """The generated types of ``packages`` import from the venv's interpreter with a clean
    environment."""
    env = {key: value for key, value in os.environ.items()
           if key not in ('PYTHONPATH', 'LD_LIBRARY_PATH', 'AMENT_PREFIX_PATH',
                          'CMAKE_PREFIX_PATH', '_ROS_WHEELS_BOOTSTRAP_COMPLETE')}
    check = '; '.join(IMPORT_CHECK[name] for name in packages)
    result = subprocess.run([sys.executable, '-c', check], env=env,
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f'build_interfaces: the built types do not import from {prefix}:\n'
                         + result.stderr)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--prefix', type=Path, default=Path(sys.prefix),
                        help='install prefix, the venv (default: this interpreter\'s)')
    parser.add_argument('--build-base', type=Path, default=ROOT / 'build' / 'interfaces',
                        help='where the CMake build trees go (default: build/interfaces)')
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                        help='parallel compile jobs (default: the CPU count)')
    parser.add_argument('--packages', nargs='+', choices=PACKAGES, metavar='PACKAGE',
                        help=f'build only these, in the usual order (default: all of '
                             f'{", ".join(PACKAGES)})')
    args = parser.parse_args(argv)
    packages = [name for name in PACKAGES if args.packages is None or name in args.packages]
    prefix = args.prefix.resolve()
    if prefix == Path(sys.base_prefix).resolve():
        raise SystemExit('build_interfaces: run this with the venv\'s python '
                         '(.venv/bin/python), not the system interpreter')
    check_python_headers()
    changed = fix_python_include_paths(prefix)
    if changed:
        print(f'build_interfaces: pointed {changed} rosidl_generator_py CMake exports at '
              f'{sysconfig.get_paths()["include"]}')
    env = build_environment(prefix)
    print(f'build_interfaces: generating and compiling {", ".join(packages)} with rosidl and '
          f'CMake (about a minute on 2 cores the first time, seconds when nothing changed; '
          f'logs in {args.build_base}/<package>/build.log)', flush=True)
    total = 0.0
    for name in packages:
        print(f'build_interfaces: {name}: configure, build, install ...', flush=True)
        seconds = build_package(name, prefix, args.build_base.resolve(), args.jobs, env)
        total += sum(seconds.values())
        steps = ', '.join(f'{step} {value:.1f} s' for step, value in seconds.items())
        print(f'build_interfaces: {name} installed into {prefix} ({cmake_generator()}: '
              f'{steps})', flush=True)
    check_imports(prefix, packages)
    print(f'build_interfaces: done in {total:.1f} s')


if __name__ == '__main__':
    main()
