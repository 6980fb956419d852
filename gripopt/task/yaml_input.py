"""Reading YAML input safely: a task file, a mount file, a design file, an override's
value; and writing a task document back.

:func:`parse_yaml` is :func:`yaml.safe_load` with the bounds an input boundary needs
(nesting depth, the size after expanding aliases, keys given twice), every failure a
:class:`~gripopt.task.errors.TaskError` naming the source and the line.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from gripopt.common.files import MAX_INPUT_BYTES, InputFileError, read_text_file
from gripopt.common.units import quoted
from gripopt.task.errors import TaskError

#: Deepest nesting of mappings and lists accepted in a YAML document.
MAX_YAML_DEPTH = 50
#: Largest YAML document accepted after expanding its aliases, in nodes plus scalar
#: characters: a "billion laughs" file of a few hundred bytes expands to 10^9 nodes.
MAX_YAML_SIZE = MAX_INPUT_BYTES


def read_input_text(path: str | Path, what: str = "file", max_bytes: int = MAX_INPUT_BYTES) -> str:
    """:func:`~gripopt.common.files.read_text_file`, its problems as :class:`TaskError`."""
    try:
        return read_text_file(path, what, max_bytes)
    except InputFileError as error:
        raise TaskError(str(error)) from None


def read_yaml(path: Path, what: str = "task file") -> dict:
    """Parse a YAML mapping, turning every failure into a :class:`TaskError`."""
    document = parse_yaml(read_input_text(path, what), str(path))
    if not isinstance(document, dict):
        sections = "object, gripper, ..." if what == "task file" else "finger: ..."
        raise TaskError(f"{path}: a {what} must be a mapping of sections ({sections})")
    return document


class _YAMLProblem(Exception):
    """Raised inside the loader; :func:`parse_yaml` turns it into a TaskError."""


class _TaskLoader(yaml.SafeLoader):
    """The safe loader with bounded nesting (its composer recurses once per level)."""

    def __init__(self, stream):
        super().__init__(stream)
        self.depth = 0

    def compose_node(self, parent, index):
        self.depth += 1
        try:
            if self.depth > MAX_YAML_DEPTH:
                mark = self.peek_event().start_mark
                raise _YAMLProblem(
                    f"nesting deeper than {MAX_YAML_DEPTH} levels at line {mark.line + 1}"
                )
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


def parse_yaml(text: str, source: str):
    """Parse one YAML document with the checks a task file needs.

    Beyond :func:`yaml.safe_load`: nesting is at most :data:`MAX_YAML_DEPTH` deep; the
    document expanded (aliases counted every time they are used) is at most
    :data:`MAX_YAML_SIZE` nodes plus scalar characters, so a "billion laughs" is refused
    before anything expands it; a key given twice in one mapping (a section twice, too)
    is an error naming both lines.

    Parameters
    ----------
    text : str
    source : str
        What ``text`` came from, the prefix of every message (a path, ``--set KEY``).

    Raises
    ------
    TaskError
    """
    loader = _TaskLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_node(node, {}, set(), ())
        return loader.construct_document(node)
    except _YAMLProblem as problem:
        raise TaskError(f"{source}: {problem}") from None
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise TaskError(f"{source}: YAML syntax error at {where}: {error.problem}") from None
    except yaml.YAMLError as error:
        raise TaskError(f"{source}: YAML syntax error: {quoted(str(error))}") from None
    except (ValueError, OverflowError, TypeError) as error:
        # the constructors of int, float and timestamp raise these for values such as
        # an integer of 5000 digits or the date 2001-13-45
        raise TaskError(f"{source}: a value cannot be read: {quoted(str(error))}") from None
    finally:
        loader.dispose()


def _check_node(node, seen: dict, active: set, keys: tuple) -> tuple[int, int]:
    """Expanded size and depth of ``node``, memoized by identity (an alias is the same
    node object as its anchor, visited once); refuses cycles, duplicate keys, and sizes
    or depths past the bounds — also when aliases nest values inside one another."""
    identity = id(node)
    if identity in seen:
        return seen[identity]
    if identity in active:
        raise _YAMLProblem(
            f"an alias at line {node.start_mark.line + 1} refers to itself (a recursive value)"
        )
    active.add(identity)
    if isinstance(node, yaml.ScalarNode):
        size, depth = 1 + len(node.value), 0
    elif isinstance(node, yaml.SequenceNode):
        children = [_check_node(child, seen, active, keys) for child in node.value]
        size = 1 + sum(s for s, _ in children)
        depth = 1 + max((d for _, d in children), default=0)
    else:
        size, depth = 1, 1
        first_lines = {}
        for key_node, value_node in node.value:
            key_size, _ = _check_node(key_node, seen, active, keys)
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            if key is not None and key != "<<":
                line = key_node.start_mark.line + 1
                if key in first_lines:
                    where = ".".join((*keys, str(key)))
                    raise _YAMLProblem(
                        f"key {quoted(where)} is given twice, at line {first_lines[key]} "
                        f"and at line {line}; keep one"
                    )
                first_lines[key] = line
            child_keys = (*keys, str(key)) if key is not None else keys
            value_size, value_depth = _check_node(value_node, seen, active, child_keys)
            size += key_size + value_size
            depth = max(depth, 1 + value_depth)
    active.discard(identity)
    if size > MAX_YAML_SIZE:
        raise _YAMLProblem(
            f"the document expands to more than {MAX_YAML_SIZE} nodes and characters "
            f"(aliases at line {node.start_mark.line + 1} repeat a value too often); "
            "write the values out"
        )
    if depth > MAX_YAML_DEPTH:
        raise _YAMLProblem(
            f"nesting deeper than {MAX_YAML_DEPTH} levels at line {node.start_mark.line + 1} "
            "(aliases nest values inside one another)"
        )
    seen[identity] = (size, depth)
    return size, depth


def to_yaml(document: dict) -> str:
    """Dump a task document (e.g. ``task.resolved.yaml``) with stable key order."""
    return yaml.safe_dump(document, sort_keys=False, allow_unicode=True)
