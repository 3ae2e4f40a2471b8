"""click options made from an options dataclass: defaults and help written once.

A command lists, per field, only how the field is spelled and parsed on the
command line (:class:`Spelling`: the flag, a click type with its range, a
conversion); the default is the field's, and the help is the field's entry
in the dataclass's numpydoc ``Parameters`` section, with Sphinx markup
removed, field names replaced by their flags and ``None`` by "none" (a
``--no-...`` flag's help is "Do not" and the field's, so write a boolean
field's entry as an imperative). :class:`DataclassCommand` adds the options
to a command when it first needs them (so the dataclass's module is imported
only then); :func:`field_values` turns the parsed values back into the
dataclass's keywords.
"""

from __future__ import annotations

import dataclasses
import re
import sys
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import click

__all__ = [
    "DataclassCommand",
    "Spelling",
    "cli_default",
    "dataclass_params",
    "field_help",
    "field_values",
    "plain_help",
]

_UNSET: Any = object()


@dataclass(frozen=True)
class Spelling:
    """How one dataclass field is spelled on the command line.

    Attributes
    ----------
    flag
        The option (``--expert-noise``); ``None`` = ``--`` and the field name
        with dashes. A boolean field that defaults to true gets
        ``--name/--no-name`` unless ``flag`` starts with ``--no-`` (then the
        flag sets the field to false).
    type
        The click type (a range for numbers); ``None``: a ``Literal`` field
        gets a :class:`click.Choice` of its values, others click's default.
    metavar
        The value's name in the help.
    to_field
        Command-line value -> field value (e.g. ``0`` -> ``None``).
    to_cli
        Field default -> command-line default (the inverse of ``to_field``).
    default
        A command-line default that is not the field's (say why in ``note``).
    note
        Appended to the help (what only the command line has).
    """

    flag: str | None = None
    type: Any = None
    metavar: str | None = None
    to_field: Callable[[Any], Any] | None = None
    to_cli: Callable[[Any], Any] | None = None
    default: Any = _UNSET
    note: str = ""


_HEADING = re.compile(r"^(\w[\w ]*)\n\s*-{3,}\n", re.M)
_ROLE = re.compile(r":([a-z]+):`(~?)([^`<]*?)(?:\s*<[^>]*>)?`")
_LITERAL = re.compile(r"``([^`]*)``")


def field_help(cls: type, *, section: str = "Parameters") -> dict[str, str]:
    """Field name -> its entry in ``cls``'s numpydoc ``Parameters`` section, one line.

    Parameters
    ----------
    cls
        A documented dataclass.
    section
        The section that documents the fields (``"Attributes"`` for a class
        documented that way). An entry naming several fields (``a, b``)
        documents each.

    Returns
    -------
    dict
        The entries' text with whitespace collapsed (markup kept).
    """
    import inspect

    doc = inspect.cleandoc(cls.__doc__ or "")
    parts = _HEADING.split(doc)
    sections = {parts[i].strip(): parts[i + 1] for i in range(1, len(parts) - 1, 2)}
    out: dict[str, list[str]] = {}
    current: list[str] | None = None
    for line in sections.get(section, "").splitlines():
        if line and not line[0].isspace():
            current = []
            for name in line.split(" : ")[0].split(","):
                out[name.strip()] = current  # the fields of one entry share its text
        elif current is not None and line.strip():
            current.append(line.strip())
    return {name: " ".join(lines) for name, lines in out.items()}


def plain_help(text: str, flags: Mapping[str, str]) -> str:
    """Help text: roles reduced to their last name, fields as their flags, literals bare.

    Parameters
    ----------
    text
        A docstring entry (:func:`field_help`).
    flags
        Field name -> its command-line flag (a literal naming a field
        becomes the flag).

    Returns
    -------
    str
    """

    def role(m: re.Match[str]) -> str:
        kind, short, name = m.group(1), m.group(2), m.group(3).strip()
        return name.rsplit(".", 1)[-1] if short and kind != "mod" else name

    def literal(m: re.Match[str]) -> str:
        body = m.group(1)
        name, eq, value = body.partition("=")
        if name in flags:
            return f"{flags[name]} {value.strip(chr(34) + chr(39))}" if eq else flags[name]
        return "none" if body == "None" else body.strip("\"'")

    return _LITERAL.sub(literal, _ROLE.sub(role, text))


def _flag(name: str, spelling: Spelling) -> str:
    return spelling.flag or "--" + name.replace("_", "-")


def cli_default(field: dataclasses.Field[Any], spelling: Spelling) -> Any:
    """The command-line default of ``field``: its own, through ``to_cli``, or the override.

    Parameters
    ----------
    field
        A field of the options dataclass.
    spelling
        How it is spelled.

    Returns
    -------
    object
    """
    if spelling.default is not _UNSET:
        return spelling.default
    if field.default is not dataclasses.MISSING:
        value = field.default
    elif field.default_factory is not dataclasses.MISSING:
        value = field.default_factory()
    else:
        return None
    if _flag(field.name, spelling).startswith("--no-"):
        return False  # the flag is unset
    return spelling.to_cli(value) if spelling.to_cli is not None else value


def _option(
    field: dataclasses.Field[Any], hint: Any, spelling: Spelling, help_text: str
) -> click.Option:
    """The click option of one field."""
    flag = _flag(field.name, spelling)
    default = cli_default(field, spelling)
    kwargs: dict[str, Any] = {"default": default, "help": help_text}
    if flag.startswith("--no-"):
        kwargs["is_flag"] = True
    elif hint is bool:
        if default is True:
            flag = f"{flag}/--no-{flag[2:]}"
        else:
            kwargs["is_flag"] = True
    else:
        choices = typing.get_args(hint) if typing.get_origin(hint) is typing.Literal else ()
        kwargs["type"] = spelling.type or (click.Choice(list(choices)) if choices else None)
        kwargs["metavar"] = spelling.metavar
    kwargs["show_default"] = default is not None and not kwargs.get("is_flag", False)
    return click.Option([flag, field.name], **kwargs)


def dataclass_params(cls: type, spellings: Mapping[str, Spelling]) -> list[click.Option]:
    """One option per field of ``cls`` named in ``spellings``, in field order.

    Parameters
    ----------
    cls
        The options dataclass (its defaults, types and docstring are read).
    spellings
        Field name -> how it is spelled; fields not named get no option.

    Returns
    -------
    list of click.Option

    Raises
    ------
    TypeError
        ``spellings`` names a field ``cls`` does not have.
    """
    docs = field_help(cls)
    fields = [f for f in dataclasses.fields(cls) if f.name in spellings]
    hints = _hints(cls, fields)
    flags = {f.name: _flag(f.name, spellings[f.name]) for f in fields}
    unknown = set(spellings) - set(flags)
    if unknown:
        raise TypeError(f"spellings name no field of {cls.__name__}: {sorted(unknown)}")
    options = []
    for f in fields:
        sp = spellings[f.name]
        text = plain_help(docs.get(f.name, ""), flags)
        if flags[f.name].startswith("--no-") and text:
            text = "Do not " + text[0].lower() + text[1:]  # the flag turns the field off
        text = " ".join(t for t in (text, sp.note) if t)
        options.append(_option(f, _strip_optional(hints[f.name]), sp, text))
    return options


class DataclassCommand(click.Command):
    """A click command whose first options are made from an options dataclass when needed.

    The dataclass (and so its module) is asked for only when the command
    parses its arguments or prints its help, so importing the module that
    defines the command stays light.

    Parameters
    ----------
    *args, **kwargs
        As for :class:`click.Command`.
    fields
        Returns the dataclass and its spellings (:func:`dataclass_params`).
    """

    def __init__(
        self, *args: Any, fields: Callable[[], tuple[type, Mapping[str, Spelling]]], **kwargs: Any
    ) -> None:
        super().__init__(*args, **kwargs)
        self._fields = fields
        self._made = False

    def get_params(self, ctx: click.Context) -> list[click.Parameter]:
        """The dataclass's options (made on the first call), then the command's own."""
        if not self._made:
            self._made = True
            self.params[:0] = dataclass_params(*self._fields())
        return super().get_params(ctx)


def _hints(cls: type, fields: list[dataclasses.Field[Any]]) -> dict[str, Any]:
    """The type hints of ``fields`` only, evaluated in the dataclass's module.

    Not :func:`typing.get_type_hints`: a field without an option may name a
    type its module imports for type checking alone (to stay light).
    """
    namespace = vars(sys.modules[cls.__module__])
    # the annotations are the dataclass's own source text (PEP 563 strings)
    return {f.name: eval(f.type, namespace) if isinstance(f.type, str) else f.type for f in fields}


def _strip_optional(hint: Any) -> Any:
    """``X | None`` -> ``X``; other hints unchanged."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if typing.get_origin(hint) in (typing.Union, types.UnionType) and len(args) == 1:
        return args[0]
    return hint


def field_values(
    cls: type, spellings: Mapping[str, Spelling], values: Mapping[str, Any]
) -> dict[str, Any]:
    """The dataclass keywords for parsed command-line ``values`` (by field name).

    Parameters
    ----------
    cls
        The options dataclass.
    spellings
        As for :func:`dataclass_options`.
    values
        click's parsed values; other keys are ignored.

    Returns
    -------
    dict
        Field name -> value, through each spelling's ``to_field`` (a
        ``--no-...`` flag negated).
    """
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name not in spellings or f.name not in values:
            continue
        sp, value = spellings[f.name], values[f.name]
        if _flag(f.name, sp).startswith("--no-"):
            value = not value
        out[f.name] = sp.to_field(value) if sp.to_field is not None else value
    return out
