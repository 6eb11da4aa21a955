"""Full ``ros2msg`` message definitions, built the way rosbag2 builds them (core: no rclpy).

rosbag2 (``rosbag2_cpp::LocalMessageDefinitionSource``) stores, for every topic type,
the type's own ``.msg`` text followed by the text of every type it depends on,
recursively and each once:

    <text of pkg/msg/Type.msg>
    ================================================================================
    MSG: std_msgs/Header
    <text of std_msgs/msg/Header.msg>
    ================================================================================
    MSG: builtin_interfaces/Time
    ...

The dependencies of a definition are the non-primitive field types, named as the
``.msg`` file writes them (a type of the same package without its package gets it
prepended), visited depth first in sorted order; a line with exactly 80 ``=`` and a
``MSG: <name>`` line precede each. This module reproduces that byte for byte from the
``.msg`` files of the ament index: ``<prefix>/share/<pkg>/msg/<Type>.msg`` for every
prefix of ``$AMENT_PREFIX_PATH`` (the colcon install tree) and the interpreter's own
prefix (``.venv``, where the ROS wheels keep std_msgs, builtin_interfaces ...).
"""

from __future__ import annotations

import functools
import json
import os
import pathlib
import re
import sys
from collections.abc import Sequence

DELIMITER = "=" * 80

# rosbag2's pattern for the field types of a .msg definition ("foo_msgs/Bar" in "foo_msgs/Bar[] bar").
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
# rosbag2's set, plus wstring (which rosbag2 would look up as a package type, and fail).
PRIMITIVE_TYPES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                             "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"})
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
MAX_DEPTH = 50


class SchemaNotFoundError(LookupError):
    """No .msg file for a type on the search path."""


def interface_search_path(extra: Sequence[os.PathLike | str] = ()) -> tuple[pathlib.Path, ...]:
    """The install prefixes searched for ``share/<pkg>/msg/<Type>.msg``, in order, without duplicates."""
    prefixes: list[pathlib.Path] = [pathlib.Path(p) for p in extra]
    prefixes += [pathlib.Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(pathlib.Path(sys.prefix))
    seen: set[str] = set()
    unique = []
    for prefix in prefixes:
        key = os.path.normpath(str(prefix))
        if key not in seen:
            seen.add(key)
            unique.append(prefix)
    return tuple(unique)


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'msg', 'Type'); ValueError otherwise."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise ValueError(f"type name {type_name!r} is not of the form 'pkg/msg/Type' or 'pkg/Type'")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def _find_file(type_name: str, suffix: str, search_path: tuple[pathlib.Path, ...]) -> pathlib.Path:
    package, namespace, name = split_type_name(type_name)
    for prefix in search_path:
        candidate = prefix / "share" / package / namespace / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    raise SchemaNotFoundError(
        f"no {namespace}/{name}{suffix} of package {package!r} (type {type_name}) under share/ of "
        + ", ".join(str(p) for p in search_path))


def definition_dependencies(text: str, package: str) -> list[str]:
    """The non-primitive field types of a .msg text, as rosbag2 finds them, sorted."""
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


def _read_text(path: pathlib.Path) -> str:
    # newline='' keeps the file's bytes as they are (rosbag2 reads it in binary).
    with open(path, encoding="utf-8", newline="") as f:
        return f.read()


@functools.lru_cache(maxsize=256)
def _message_definition(type_name: str, search_path: tuple[pathlib.Path, ...]) -> str:
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise SchemaNotFoundError(f"dependency depth above {MAX_DEPTH} resolving {type_name}")
        package = split_type_name(name)[0]
        text = _read_text(_find_file(name, ".msg", search_path))
        result = text
        for dep in definition_dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                result += f"\n{DELIMITER}\nMSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(type_name, MAX_DEPTH)


def message_definition(type_name: str, search_path: Sequence[os.PathLike | str] | None = None) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` ('pkg/msg/Type'), as rosbag2 writes it.

    Raises SchemaNotFoundError when the type's or a dependency's .msg file is not found.
    """
    path = tuple(pathlib.Path(p) for p in search_path) if search_path is not None else interface_search_path()
    return _message_definition(type_name, path)


def type_description_hash(type_name: str, search_path: Sequence[os.PathLike | str] | None = None) -> str:
    """The type's RIHS01 hash from its generated ``<Type>.json`` type description, or '' if none."""
    path = tuple(pathlib.Path(p) for p in search_path) if search_path is not None else interface_search_path()
    package, namespace, name = split_type_name(type_name)
    full_name = f"{package}/{namespace}/{name}"
    try:
        description = json.loads(_read_text(_find_file(type_name, ".json", path)))
    except (SchemaNotFoundError, ValueError, OSError):
        return ""
    for entry in description.get("type_hashes", []):
        if entry.get("type_name") == full_name:
            return str(entry.get("hash_string", ""))
    return ""
