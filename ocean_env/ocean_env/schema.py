"""Field specifications shared by the ocean_env dataclasses and the scenario loader.

Every validated dataclass of this package declares its fields with :func:`spec`
(unit, allowed range, choices, documentation) and calls :func:`check_fields`
from ``__post_init__``. The same metadata drives the YAML loader
(``ocean_env.scenario``) and the schema table of ``docs/ocean_env.md``, so a
range is written once and enforced the same way whether an object is built in
Python or loaded from a file.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import types
import typing
from typing import Any

import numpy as np

_SPEC_KEY = 'ocean_env_spec'


class FieldError(ValueError):
    """A field holds a value outside what is allowed.

    Parameters
    ----------
    path : str
        Dotted path of the field relative to the object being built, e.g.
        ``'core_radius_m'`` or ``'vortices[2].core_radius_m'``. Empty for the
        object itself.
    value : object
        The offending value (``MISSING_VALUE`` for a missing key).
    allowed : str
        Human-readable description of what is allowed.
    problem : str
        What is wrong, e.g. ``'out of range'``, ``'unknown key'``.
    """

    def __init__(self, path: str, value: Any, allowed: str, problem: str = 'invalid value') -> None:
        self.path = path
        self.value = value
        self.allowed = allowed
        self.problem = problem
        super().__init__(self._message())

    def _message(self) -> str:
        where = self.path if self.path else '(top level)'
        shown = '<missing>' if self.value is MISSING_VALUE else _show(self.value)
        return f'{where}: {self.problem} (value: {shown}); allowed: {self.allowed}'

    def prefixed(self, prefix: str) -> 'FieldError':
        """The same error with ``prefix`` prepended to its path."""
        return FieldError(join_path(prefix, self.path), self.value, self.allowed, self.problem)


class _Missing:
    def __repr__(self) -> str:
        return '<missing>'


MISSING_VALUE = _Missing()


def _show(value: Any) -> str:
    if isinstance(value, (dict, list, tuple)):
        text = repr(value)
        return text if len(text) <= 80 else text[:77] + '...'
    return repr(value)


def join_path(prefix: str, child: str) -> str:
    """Join two dotted-path fragments (``'a[1]'`` + ``'b'`` -> ``'a[1].b'``)."""
    if not prefix:
        return child
    if not child:
        return prefix
    if child.startswith('['):
        return prefix + child
    return f'{prefix}.{child}'


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """Validation and documentation metadata of one dataclass field.

    Bounds apply to a number, or to each item of a tuple of numbers.
    """

    unit: str = ''
    doc: str = ''
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple[str, ...] | None = None
    allow_inf: bool = False
    length: int | None = None
    key: str | None = None
    nonempty: bool = False

    def describe(self, kind: str) -> str:
        """What a value of this field may be, e.g. ``'a finite number > 0 [m]'``."""
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        parts = []
        if self.gt is not None:
            parts.append(f'> {self.gt:g}')
        if self.ge is not None:
            parts.append(f'>= {self.ge:g}')
        if self.lt is not None:
            parts.append(f'< {self.lt:g}')
        if self.le is not None:
            parts.append(f'<= {self.le:g}')
        bounds = (' ' + ' and '.join(parts)) if parts else ''
        unit = f' [{self.unit}]' if self.unit else ''
        finite = 'a number (.inf allowed)' if self.allow_inf else 'a finite number'
        if kind == 'float':
            return f'{finite}{bounds}{unit}'
        if kind == 'int':
            return f'an integer{bounds}{unit}'
        if kind == 'str':
            return 'a non-empty string' if self.nonempty else 'a string'
        if kind == 'bool':
            return 'true or false'
        if kind == 'floats':
            count = f'{self.length} ' if self.length is not None else ''
            return f'a list of {count}{finite.replace("a ", "", 1)}s{bounds}{unit}'
        return kind


def spec(default: Any = dataclasses.MISSING, *, default_factory: Any = dataclasses.MISSING,
         unit: str = '', doc: str = '', ge: float | None = None, gt: float | None = None,
         le: float | None = None, lt: float | None = None, choices: tuple[str, ...] | None = None,
         allow_inf: bool = False, length: int | None = None, key: str | None = None,
         nonempty: bool = False) -> Any:
    """A dataclass field carrying a :class:`FieldSpec` (see that class)."""
    meta = {_SPEC_KEY: FieldSpec(unit=unit, doc=doc, ge=ge, gt=gt, le=le, lt=lt, choices=choices,
                                 allow_inf=allow_inf, length=length, key=key, nonempty=nonempty)}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@dataclasses.dataclass(frozen=True)
class FieldInfo:
    """A resolved field: its Python name, YAML key, kind and spec.

    ``kind`` is one of ``'float'``, ``'int'``, ``'str'``, ``'bool'``,
    ``'floats'`` (tuple of floats), ``'section'`` (a nested dataclass),
    ``'sections'`` (a tuple of dataclasses).
    """

    name: str
    key: str
    kind: str
    optional: bool
    target: type | None
    spec: FieldSpec
    field: dataclasses.Field


def _unwrap_optional(hint: Any) -> tuple[Any, bool]:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(hint)) == 2:
            return args[0], True
    return hint, False


@functools.cache
def field_infos(cls: type) -> tuple[FieldInfo, ...]:
    """The validated fields of a dataclass, in declaration order."""
    hints = typing.get_type_hints(cls)
    infos = []
    for f in dataclasses.fields(cls):
        fspec = f.metadata.get(_SPEC_KEY)
        if fspec is None:
            continue
        hint, optional = _unwrap_optional(hints[f.name])
        target = None
        if hint is float:
            kind = 'float'
        elif hint is bool:
            kind = 'bool'
        elif hint is int:
            kind = 'int'
        elif hint is str:
            kind = 'str'
        elif dataclasses.is_dataclass(hint):
            kind, target = 'section', hint
        elif typing.get_origin(hint) is tuple:
            args = typing.get_args(hint)
            if len(args) != 2 or args[1] is not Ellipsis:
                raise TypeError(f'{cls.__name__}.{f.name}: only tuple[X, ...] is supported')
            if args[0] is float:
                kind = 'floats'
            elif dataclasses.is_dataclass(args[0]):
                kind, target = 'sections', args[0]
            else:
                raise TypeError(f'{cls.__name__}.{f.name}: unsupported item type {args[0]!r}')
        else:
            raise TypeError(f'{cls.__name__}.{f.name}: unsupported type {hint!r}')
        infos.append(FieldInfo(name=f.name, key=fspec.key or f.name, kind=kind, optional=optional,
                               target=target, spec=fspec, field=f))
    return tuple(infos)


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _check_float(path: str, value: Any, fspec: FieldSpec) -> float:
    allowed = fspec.describe('float')
    if not _is_number(value):
        raise FieldError(path, value, allowed, f'wrong type {type(value).__name__}')
    number = float(value)
    if math.isnan(number) or (math.isinf(number) and not fspec.allow_inf):
        raise FieldError(path, value, allowed, 'not finite')
    _check_bounds(path, value, number, fspec, allowed)
    return number


def _check_bounds(path: str, value: Any, number: float, fspec: FieldSpec, allowed: str) -> None:
    ok = ((fspec.gt is None or number > fspec.gt) and (fspec.ge is None or number >= fspec.ge)
          and (fspec.lt is None or number < fspec.lt) and (fspec.le is None or number <= fspec.le))
    if not ok:
        raise FieldError(path, value, allowed, 'out of range')


def check_value(path: str, value: Any, info: FieldInfo) -> Any:
    """Check (and normalise: int to float, list to tuple) one field value.

    Raises
    ------
    FieldError
        When the value has the wrong type or lies outside the field's range.
    """
    fspec = info.spec
    if value is None:
        if info.optional:
            return None
        raise FieldError(path, value, fspec.describe(info.kind), 'null is not allowed')
    kind = info.kind
    if kind == 'float':
        return _check_float(path, value, fspec)
    if kind == 'int':
        allowed = fspec.describe('int')
        if not isinstance(value, numbers.Integral) or isinstance(value, bool):
            raise FieldError(path, value, allowed, f'wrong type {type(value).__name__}')
        _check_bounds(path, value, float(value), fspec, allowed)
        return int(value)
    if kind == 'bool':
        if not isinstance(value, bool):
            raise FieldError(path, value, fspec.describe('bool'), f'wrong type {type(value).__name__}')
        return value
    if kind == 'str':
        allowed = fspec.describe('str')
        if not isinstance(value, str):
            raise FieldError(path, value, allowed, f'wrong type {type(value).__name__}')
        if fspec.nonempty and not value.strip():
            raise FieldError(path, value, allowed, 'empty string')
        if fspec.choices is not None and value not in fspec.choices:
            raise FieldError(path, value, allowed, 'not a known choice')
        return value
    if kind == 'floats':
        allowed = fspec.describe('floats')
        if not isinstance(value, (list, tuple)) and not hasattr(value, '__array__'):
            raise FieldError(path, value, allowed, f'wrong type {type(value).__name__}')
        items = list(value)
        if fspec.length is not None and len(items) != fspec.length:
            raise FieldError(path, value, allowed, f'wrong length {len(items)}')
        return tuple(_check_float(f'{path}[{i}]', item, fspec) for i, item in enumerate(items))
    if kind == 'section':
        if not isinstance(value, info.target):
            raise FieldError(path, value, f'a {info.target.__name__}', f'wrong type {type(value).__name__}')
        return value
    if kind == 'sections':
        if not isinstance(value, (list, tuple)):
            raise FieldError(path, value, f'a list of {info.target.__name__}', f'wrong type {type(value).__name__}')
        for i, item in enumerate(value):
            if not isinstance(item, info.target):
                raise FieldError(f'{path}[{i}]', item, f'a {info.target.__name__}',
                                 f'wrong type {type(item).__name__}')
        return tuple(value)
    raise AssertionError(kind)


def check_fields(obj: Any) -> None:
    """Validate and normalise every :func:`spec` field of a frozen dataclass in place.

    Called from ``__post_init__``. Error paths use the YAML keys.
    """
    for info in field_infos(type(obj)):
        value = getattr(obj, info.name)
        checked = check_value(info.key, value, info)
        if checked is not value:
            # Frozen dataclass: normalising int -> float and list -> tuple at
            # construction keeps equality and hashing consistent afterwards.
            object.__setattr__(obj, info.name, checked)
