#!/usr/bin/env python3
"""Rewrite the wheel builder's include paths in the venv's exported CMake files.

The ROS 2 Jazzy wheels on PyPI were built in a manylinux image whose interpreter
lives in /opt/python/cp311-cp311. Their exported CMake targets keep that
interpreter's Python and numpy include directories, and CMake refuses an imported
target whose include path does not exist. This rewrites the two prefixes, in the
venv's own *.cmake files only, to the running interpreter's include directory and
the venv's numpy. Running it again changes nothing.

Usage: fix_wheel_cmake_paths.py VENV_DIR
Exit 0 on success (prints how many files changed), 2 on bad arguments.
"""

from __future__ import annotations

import pathlib
import sys
import sysconfig

BUILDER_PYTHON_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILDER_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: fix_wheel_cmake_paths.py VENV_DIR", file=sys.stderr)
        return 2
    venv = pathlib.Path(argv[1]).resolve()
    share = venv / "share"
    if not share.is_dir():
        print(f"fix_wheel_cmake_paths: {share} is not a directory (is VENV_DIR a venv with the ROS wheels?)",
              file=sys.stderr)
        return 2
    python_include = sysconfig.get_paths()["include"]
    if not pathlib.Path(python_include, "Python.h").is_file():
        print(f"fix_wheel_cmake_paths: no Python.h in {python_include}", file=sys.stderr)
        return 1
    import numpy  # the venv's numpy: the one the generated extensions are built against

    numpy_include = numpy.get_include()
    # Longest prefix first: the numpy path starts with neither, but keep the order safe.
    replacements = [(BUILDER_NUMPY_INCLUDE, numpy_include), (BUILDER_PYTHON_INCLUDE, python_include)]
    changed = 0
    for path in sorted(share.rglob("*.cmake")):
        text = path.read_text(encoding="utf-8")
        new_text = text
        for old, new in replacements:
            new_text = new_text.replace(old, new)
        if new_text != text:
            tmp = path.with_name(path.name + ".tmp")
            tmp.write_text(new_text, encoding="utf-8")
            tmp.replace(path)
            changed += 1
    print(f"fix_wheel_cmake_paths: {changed} file(s) rewritten under {share}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
