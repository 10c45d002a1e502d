"""Rewrite the build-machine paths baked into the Jazzy PyPI wheels' CMake exports.

The ros-python-wheels were built under /opt/python/cp311-cp311; their exported CMake files
name that interpreter's include directory and numpy's include directory, which do not exist
here, so rosidl_generate_interfaces fails at configure time with "Imported target ...
includes non-existent path" (docs/ros2_on_pip.md, fix 1). This rewrites both paths to
this interpreter's. Idempotent: a second run changes nothing.
Usage: python fix_wheel_cmake.py PREFIX
"""

from pathlib import Path
import re
import sys
import sysconfig

import numpy

_PYTHON_INCLUDE = re.compile(r'/opt/python/cp3\d+-cp3\d+/include/python3\.\d+')
_NUMPY_INCLUDE = re.compile(
    r'/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_?core/include')


def fix_prefix(prefix: Path) -> int:
    """Rewrite every *.cmake file under PREFIX/share; return how many files changed."""
    python_include = sysconfig.get_paths()['include']
    numpy_include = numpy.get_include()
    changed = 0
    for path in sorted((prefix / 'share').glob('*/cmake/*.cmake')):
        text = path.read_text()
        fixed = _NUMPY_INCLUDE.sub(numpy_include, text)
        fixed = _PYTHON_INCLUDE.sub(python_include, fixed)
        if fixed != text:
            path.write_text(fixed)
            changed += 1
    return changed


def main() -> int:
    """Rewrite the CMake exports under PREFIX (the one argument); the exit code."""
    if len(sys.argv) != 2:
        print('usage: fix_wheel_cmake.py PREFIX', file=sys.stderr)
        return 2
    changed = fix_prefix(Path(sys.argv[1]))
    print(f'fix_wheel_cmake: {changed} CMake file(s) rewritten')
    return 0


if __name__ == '__main__':
    sys.exit(main())
