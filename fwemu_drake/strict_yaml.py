"""Strict YAML: the one loader of every parameter, scenario and sweep file.

This module owns :class:`ParameterError` (what every refusal of bad input raises) and the strict loading:
:func:`parse_yaml` (PyYAML's safe parser, refusing a repeated key), :func:`check_yaml_keys` (the parsed
mapping walked against a dataclass schema, so an unknown key or a mistyped value is named by its dotted
path, with a suggestion), :func:`read_text` and :func:`load_typed` (Drake's ``yaml_load_typed`` after
both). It imports nothing of the package's, so every layer may use it.

A file loaded without ``defaults`` is parsed once per process and text: the loaded instance is kept (the
:data:`LOADED_CACHE_SIZE` most recent) and each caller gets a deep copy of it, so the vehicle files a sweep's
runs all read cost their parse once.
"""

import collections
import copy
import dataclasses
import difflib
import threading
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed


class ParameterError(ValueError):
    """A parameter or scenario value is missing, unknown or non-physical."""


def _type_name(field_type: object) -> str:
    return getattr(field_type, "__name__", str(field_type))


def _is_number(value: object) -> bool:
    """Whether YAML gave a number, or text that reads as one (YAML 1.1 reads ``1e-6`` as text; so does Drake)."""
    try:
        float(value)
    except ValueError:
        return False
    return True


def _check_value(value: object, field_type: object, path: str) -> None:
    """Raises ParameterError, naming ``path``, if a YAML value cannot be of ``field_type``."""
    origin, args = typing.get_origin(field_type), typing.get_args(field_type)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return
        (field_type,) = [a for a in args if a is not type(None)]
        origin, args = typing.get_origin(field_type), typing.get_args(field_type)
    if dataclasses.is_dataclass(field_type) or hasattr(field_type, "__fields__"):
        if value is None:
            raise ParameterError(f"'{path}' is empty: give its keys or leave it out")
        check_yaml_keys(value, field_type, path)
    elif origin is list:
        if value is None or not isinstance(value, list):
            raise ParameterError(f"'{path}' must be a list, got {value!r}")
        for i, item in enumerate(value):
            _check_value(item, args[0], f"{path}[{i}]")
    elif field_type is float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)) or not _is_number(value):
            raise ParameterError(f"'{path}' must be a number, got {value!r}")
    elif field_type is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"'{path}' must be an integer, got {value!r}")
    elif field_type in (str, bool) and not isinstance(value, field_type):
        raise ParameterError(f"'{path}' must be a {_type_name(field_type)}, got {value!r}")


def check_yaml_keys(raw: object, schema: type, where: str) -> None:
    """Raises :class:`ParameterError` for any key of ``raw`` unknown to ``schema``, or a value of the wrong type.

    Args:
        raw: the parsed YAML mapping (nested dicts and lists).
        schema: the dataclass that the mapping must fit.
        where: dotted path of ``raw`` for the error message ("" at the top).
    """
    if raw is None:
        return
    if not isinstance(raw, dict):
        raise ParameterError(
            f"'{where or schema.__name__}' must be a mapping of keys to values, got {raw!r}"
        )
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        names = [f.name for f in dataclasses.fields(schema)]
    else:  # a Drake binding with YAML fields, e.g. SimulatorConfig
        hints = {field.name: field.type for field in schema.__fields__}
        names = list(hints)
    for key, value in raw.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in names:
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ParameterError(f"unknown key '{path}'{hint}; known keys: {', '.join(names)}")
        _check_value(value, hints[key], path)


_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's parser where PyYAML has it


class _StrictLoader(_SAFE_LOADER):
    """PyYAML's safe loader (libyaml's parser where available), refusing a mapping that repeats a key."""


def _strict_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ParameterError(f"duplicate key '{key}' (line {key_node.start_mark.line + 1}; first on line "
                                 f"{seen[key] + 1})")
        seen[key] = key_node.start_mark.line
    return _SAFE_LOADER.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _strict_mapping)


def parse_yaml(text: str, source: str) -> object:
    """Parses YAML text strictly (duplicate keys are errors); raises ParameterError naming ``source``."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)
    except ParameterError as e:
        raise ParameterError(f"{source}: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        context = getattr(e, "context", None)
        raise ParameterError(f"{source} is not valid YAML{where}: {problem}"
                             f"{f' ({context})' if context else ''}") from None


def read_text(filename: str | Path, what: str) -> str:
    """Returns a file's text; raises ParameterError naming ``what`` and the file if it cannot be read."""
    try:
        return Path(filename).read_text()
    except (OSError, UnicodeDecodeError) as e:
        reason = e.strerror if isinstance(e, OSError) else "not UTF-8 text"
        raise ParameterError(f"cannot read {what} {filename}: {reason}") from None


LOADED_CACHE_SIZE = 32
"""How many loaded ``(schema, text)`` pairs :func:`load_typed` keeps."""
_loaded: collections.OrderedDict = collections.OrderedDict()
_loaded_lock = threading.Lock()


def load_typed(schema: type, *, filename: str | Path | None = None, data: str | None = None,
               defaults: object | None = None, source: str | None = None) -> object:
    """Loads YAML into a dataclass with strict keys and errors that name the field.

    Args:
        schema: the dataclass type.
        filename: a YAML file to read, or
        data: YAML text.
        defaults: an instance of ``schema`` that the YAML is merged over
            (``yaml_load_typed``'s layering); None starts from the schema's defaults.
        source: what to call the YAML in messages (default: the file name, or "<yaml text>").

    Returns:
        A ``schema`` instance (a fresh one: the caller may change it).

    Raises:
        ParameterError: unreadable file, malformed YAML, duplicate or unknown key,
            or a value of the wrong type.
    """
    source = source or (str(filename) if filename is not None else "<yaml text>")
    text = read_text(filename, "file") if filename is not None else data
    key = (schema, text)
    with _loaded_lock:
        kept = _loaded.get(key) if defaults is None else None
        if kept is not None:
            _loaded.move_to_end(key)
    if kept is not None:
        return copy.deepcopy(kept)
    loaded = _load_checked(schema, text, defaults, source)
    if defaults is None:
        with _loaded_lock:
            _loaded[key] = copy.deepcopy(loaded)
            while len(_loaded) > LOADED_CACHE_SIZE:
                _loaded.popitem(last=False)
    return loaded


def _load_checked(schema: type, text: str, defaults: object | None, source: str) -> object:
    """:func:`load_typed` 's parse, key check and typed load."""
    raw = parse_yaml(text, source)
    check_yaml_keys(raw, schema, "")
    try:
        if defaults is None:
            return yaml_load_typed(schema=schema, data=text)
        return yaml_load_typed(schema=schema, data=text, defaults=defaults)
    except Exception as e:  # yaml_load_typed reports type errors without a path.
        raise ParameterError(f"{source}: {e}") from None
