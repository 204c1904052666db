"""Strict YAML reading shared by protocols and parameter sets.

Differences from ``yaml.safe_load``: a duplicated key is an error (PyYAML
silently keeps the last one), a document nested deeper than :data:`MAX_DEPTH` levels
is refused (before PyYAML's own recursion gives out, and before any code walks it),
and syntax errors become one-line :class:`~gsh_lab.errors.InputError` messages naming
the file and line.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from gsh_lab.errors import InputError

#: the deepest nesting of mappings and lists a file may have (the shipped protocols reach
#: about 10: repeat blocks nest 3 levels each)
MAX_DEPTH = 64
#: libyaml's parser where PyYAML was built with it (the same documents, several times
#: faster to read: part of a short run's start-up), else PyYAML's own
_BASE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _StrictLoader(_BASE_LOADER):
    pass


def _construct_mapping(loader, node: yaml.MappingNode, deep: bool = False):
    loader.flatten_mapping(node)
    mapping = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, (str, int, float, bool)) and key is not None:
            line = key_node.start_mark.line + 1
            raise InputError(f"line {line}: a key must be a plain name, got {key!r}")
        if key in mapping:
            line = key_node.start_mark.line + 1
            raise InputError(f"line {line}: duplicate key {key!r}")
        mapping[key] = loader.construct_object(value_node, deep=deep)
    return mapping


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def check_depth(data, source: str | None = None) -> None:
    """Refuse ``data`` (parsed YAML or JSON) nested deeper than :data:`MAX_DEPTH` levels,
    naming the key path where it goes too deep (walked without recursion)."""
    stack = [(data, "", 0)]
    while stack:
        node, path, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise InputError(f"nested more than {MAX_DEPTH} levels deep", source,
                             path.lstrip(".") or None)
        if isinstance(node, dict):
            stack.extend((v, f"{path}.{k}", depth + 1) for k, v in node.items())
        elif isinstance(node, list):
            stack.extend((v, f"{path}[{i}]", depth + 1) for i, v in enumerate(node))


def load_yaml_text(text: str, source: str):
    """Parse YAML ``text``; errors name ``source``."""
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except InputError as exc:
        raise InputError(exc.message, source=source) from None
    except RecursionError:
        raise InputError(f"invalid YAML: nested more than {MAX_DEPTH} levels deep",
                         source=source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"{where}invalid YAML: {problem}", source=source) from None
    check_depth(data, source)
    return data


def read_yaml_file(path: Path):
    """Read and parse a YAML file; returns ``(data, text)``."""
    source = path.name
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        from gsh_lab.fileio import reason

        why = reason(exc) if isinstance(exc, OSError) else "not UTF-8 text"
        raise InputError(f"cannot read file: {why}", source=str(path)) from None
    return load_yaml_text(text, source), text
