"""The settings of a config group as help text, read from its dataclass.

Each line is ``group.key  type = default  meaning``: the type and default from the dataclass
fields, the meaning from the field's own comment, else its entry in the class docstring's
``Attributes:`` section, else the comment block just above the field.
"""

from __future__ import annotations

import inspect
import re
import textwrap
from dataclasses import MISSING, fields, is_dataclass
from functools import cache
from typing import Any

from robodiag.settings import default_of, describe, field_types

_FIELD = re.compile(r"^\s+(\w+)\s*:[^#]*?(?:#\s*(.*))?$")
_COMMENT = re.compile(r"^\s+#\s?(.*)$")


@cache
def field_notes(schema: type) -> dict[str, str]:
    """Field name -> its one-line meaning, from the class source and docstring."""
    notes: dict[str, str] = {}
    doc = inspect.getdoc(schema) or ""
    if "Attributes:" in doc:
        body = doc.split("Attributes:", 1)[1]
        for entry in re.split(r"\n(?=\s{4}\w[\w, ]*:)", "\n" + body):
            head, _, text = entry.strip().partition(":")
            for name in (n.strip() for n in head.split(",")):
                if name.isidentifier():
                    notes[name] = " ".join(text.split()).replace("``", "")
    try:
        lines = inspect.getsource(schema).splitlines()
    except (OSError, TypeError):
        return notes
    names = {f.name for f in fields(schema)}
    above: list[str] = []
    for line in lines:
        comment = _COMMENT.match(line)
        if comment:
            above.append(comment.group(1))
            continue
        match = _FIELD.match(line)
        if match and match.group(1) in names:
            name, inline = match.group(1), match.group(2)
            if inline:
                notes[name] = inline.strip().replace("``", "")
            elif name not in notes and above:
                notes[name] = " ".join(" ".join(above).split()).replace("``", "")
        above = []
    return notes


def _shown(value: Any) -> str:
    if value is MISSING:
        return "(required)"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    return repr(value) if isinstance(value, str) else str(value)


def setting_rows(schema: type, prefix: str) -> list[tuple[str, str, str, str]]:
    """(dotted key, type, default, meaning) of every field, nested settings flattened."""
    rows = []
    hints, notes = field_types(schema), field_notes(schema)
    for f in fields(schema):
        key, hint = f"{prefix}.{f.name}", hints[f.name]
        default = default_of(f)
        if is_dataclass(default):
            rows += setting_rows(type(default), key)
            continue
        rows.append((key, describe(hint), _shown(default), notes.get(f.name, "")))
    return rows


def summary(name: str, schema: type) -> str:
    """The first sentence of the dataclass's docstring, without markup ("" without one)."""
    doc = schema.__doc__ or ""
    if doc.startswith(f"{schema.__name__}("):  # the dataclass's generated signature
        return ""
    text = " ".join(inspect.cleandoc(doc).split("\n\n", 1)[0].split()).replace("``", "")
    text = re.sub(rf"^{re.escape(name)}(\s*\([^)]*\))?:\s*", "", text)
    first = re.split(r"(?<=[.;])\s", text, maxsplit=1)[0]
    return first[:1].upper() + first[1:]


def group_help(name: str, schema: type, width: int = 100) -> list[str]:
    """The help lines of one settings group: its summary, then one line per key."""
    summary_ = summary(name, schema)
    lines = textwrap.wrap(summary_, width, initial_indent=f"{name}: ",
                          subsequent_indent="  ") if summary_ else [f"{name}:"]
    rows = setting_rows(schema, name)
    key_width = min(max(len(r[0]) for r in rows) if rows else 0, 40)
    for key, kind, default, note in rows:
        head = f"  {key:<{key_width}}  {kind} = {default}"
        if len(head) > width:
            head = head[: width - 3] + "..."
        if note and len(head) + 2 + len(note) <= width:
            lines.append(f"{head}  {note}")
        else:
            lines.append(head)
            if note:
                lines += textwrap.wrap(note, width, initial_indent=" " * 6,
                                       subsequent_indent=" " * 6)
    return lines


def component_help(group: str, kind: str, width: int = 100) -> list[str]:
    """Every registered component of a component group with its parameters and defaults."""
    from robodiag import registry

    lines = [f"{group}: a registered {kind} by name ({group}=<name>, {group}.<param>=value)"]
    for name in registry.names(kind):
        params = []
        for p in registry.parameters(kind, name).values():
            params.append(p.name if p.default is inspect.Parameter.empty
                          else f"{p.name}={_shown(p.default)}")
        lines += textwrap.wrap(", ".join(params) or "no parameters", width,
                               initial_indent=f"  {name:<20} ", subsequent_indent=" " * 23)
    return lines


def settings_groups() -> dict[str, type]:
    """Every settings group of the composed schema: the core's and the plugins'."""
    from robodiag import registry
    from robodiag.schema import RobodiagSchema

    groups: dict[str, type] = {}
    for f in fields(RobodiagSchema):
        default = default_of(f)
        if is_dataclass(default) and f.name != "pipeline":  # a pipeline is a DAG, not settings
            groups[f.name] = type(default)
    for name, group in registry.groups().items():
        if group.schema is not None:
            groups[name] = group.schema
    return dict(sorted(groups.items()))
