"""Every perception option on the command line, generated from the option tree.

:class:`pipetrack.vision.VisionOptions` is the one place the options, their
types, defaults and docs are written. This module turns it into

* ``--vision-set GROUP.FIELD=VALUE`` (repeatable) on the commands that
  perceive: VALUE is read as a TOML value (a bare word is a string; ``false``
  switches off an option whose off value is ``None``), and every setting goes
  through :meth:`VisionOptions.updated_from <pipetrack.vision.VisionOptions.updated_from>`,
  the path a ``--vision FILE.toml`` takes, on top of that file; a bad key or
  value is a one-line :class:`~pipetrack.errors.ConfigError` (exit 2);
* the rows of ``pipetrack vision options``: every ``group.field``, its type,
  its default and the first sentence of its entry in the group's numpydoc
  ``Attributes`` section.

Nothing here re-types a default or a field name: a new field of a group is
settable and listed as soon as it exists.
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import click

from pipetrack.cli._dataclass_options import field_help, plain_help
from pipetrack.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim import Scenario
    from pipetrack.vision import VisionOptions

__all__ = [
    "OptionRow",
    "apply_vision_set",
    "option_rows",
    "parse_vision_set",
    "scenario_with_vision_set",
    "type_text",
    "vision_options",
    "vision_set_option",
]

OPTION = "--vision-set"

#: ``--vision-set GROUP.FIELD=VALUE``, shared by the commands that perceive.
vision_set_option = click.option(
    OPTION,
    "vision_set",
    multiple=True,
    metavar="GROUP.FIELD=VALUE",
    help="Set one perception option, e.g. --vision-set recovery.far_hysteresis=false "
    "(repeatable; VALUE is a TOML value, a bare word a string, false switches off an "
    "option whose default is none); set on top of --vision FILE, validated as that file is. "
    "`pipetrack vision options` lists every GROUP.FIELD with its type and default.",
)


def parse_vision_set(items: Sequence[str]) -> dict[str, Any]:
    """``GROUP.FIELD=VALUE`` items as a mapping of group tables (and flat keys).

    Parameters
    ----------
    items
        The ``--vision-set`` values; ``method=VALUE`` and a bare flat name
        (``band=[0, 80]``) are accepted too, as in a TOML file.

    Returns
    -------
    dict
        ``{"recovery": {"far_hysteresis": False}, "method": "lines"}``, the
        shape :meth:`VisionOptions.updated_from` reads.

    Raises
    ------
    ConfigError
        An item without ``=`` or without a key.
    """
    import tomllib

    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key or key.startswith(".") or key.endswith("."):
            raise ConfigError(
                f"{OPTION}: expected GROUP.FIELD=VALUE, e.g. threshold.polarity=dark, got {item!r}"
            )
        try:
            value: Any = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        group, dot, name = key.partition(".")
        if dot:
            table = out.setdefault(group, {})
            if not isinstance(table, dict):  # "method=..." then "method.x=..."
                raise ConfigError(f"{OPTION}: {key}: {group} is not a group of options")
            table[name] = value
        else:
            out[key] = value
    return out


def apply_vision_set(options: VisionOptions, items: Sequence[str]) -> VisionOptions:
    """``options`` with the ``--vision-set`` items set (all at once, then validated).

    Parameters
    ----------
    options
        The options to start from (the defaults or a ``--vision`` file's).
    items
        ``GROUP.FIELD=VALUE`` strings.

    Returns
    -------
    VisionOptions

    Raises
    ------
    ConfigError
        ``"--vision-set: GROUP.FIELD: expected ..., got ..."``: one line.
    """
    data = parse_vision_set(items)
    try:
        return options.updated_from(data, source=OPTION)
    except ConfigError as exc:
        raise ConfigError(_dotted(str(exc), data)) from None


def _dotted(message: str, data: Mapping[str, Any]) -> str:
    """Name an option given as ``GROUP.FIELD`` that way in a message naming its flat name."""
    for group, table in data.items():
        if not isinstance(table, Mapping):
            continue
        for name in table:
            flat = f"{OPTION}: {name}: "
            if message.startswith(flat):
                return f"{OPTION}: {group}.{name}: " + message[len(flat) :]
    return message


def vision_options(
    vision_file: str | None, method: str | None, vision_set: Sequence[str] = ()
) -> VisionOptions | None:
    """``--vision FILE``, then ``--vision-set`` and ``--method`` on top; ``None`` = defaults.

    Parameters
    ----------
    vision_file
        A TOML file of options, or None.
    method
        ``--method``, or None.
    vision_set
        ``--vision-set`` items.

    Returns
    -------
    VisionOptions or None
        None when no option was given (the library's defaults apply).
    """
    from pipetrack.vision import VisionOptions

    vision = None if vision_file is None else VisionOptions.from_toml(vision_file)
    if vision_set:
        vision = apply_vision_set(vision or VisionOptions(), vision_set)
    if method is not None:
        vision = (vision or VisionOptions()).updated(method=method)
    return vision


class OptionRow(NamedTuple):
    """One line of ``pipetrack vision options``.

    Attributes
    ----------
    key
        ``group.field`` (``method`` for the method).
    type
        The field's type, as text (a ``Literal`` as its values).
    default
        The field's default, as Python writes it (``None`` is set with ``false``).
    doc
        The first sentence of the field's documentation.
    """

    key: str
    type: str
    default: str
    doc: str


def option_rows() -> list[OptionRow]:
    """Every option of :class:`~pipetrack.vision.VisionOptions`, from its dataclasses.

    Returns
    -------
    list of OptionRow
        ``method`` first, then the groups in stage order, each in field order.
    """
    from pipetrack.vision.options import GROUPS, VisionOptions

    groups = (("", VisionOptions), *((f"{g}.", c) for g, c in GROUPS.items()))
    # a field named in a doc is shown as its key (``camera`` -> segments.camera)
    keys = {f.name: p + f.name for p, c in groups for f in dataclasses.fields(c)}
    rows = []
    for prefix, cls in groups:
        docs = field_help(cls, section="Attributes")
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            if prefix == "" and f.name in GROUPS:
                continue  # a group: its fields are listed under it
            rows.append(
                OptionRow(
                    prefix + f.name,
                    type_text(hints[f.name]),
                    repr(_default(f)),
                    _first_sentence(plain_help(docs.get(f.name, ""), keys)),
                )
            )
    return rows


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    factory: Any = f.default_factory
    return factory()


_SENTENCE_END = re.compile(r"(?<=\.)\s+(?=[A-Z])")


def _first_sentence(text: str) -> str:
    return _SENTENCE_END.split(text, maxsplit=1)[0]


def type_text(hint: Any) -> str:
    """A type hint as short text: ``int | None``, ``'bgr' | 'rgb'``, ``tuple[int, int]``.

    Parameters
    ----------
    hint
        An evaluated type hint.

    Returns
    -------
    str
    """
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_text(a) for a in args)
    if hint is type(None):
        return "None"
    if origin is not None:
        return (
            f"{getattr(origin, '__name__', str(origin))}[{', '.join(type_text(a) for a in args)}]"
        )
    return getattr(hint, "__name__", str(hint))


def scenario_with_vision_set(scenario: Scenario, items: Sequence[str]) -> Scenario:
    """``scenario`` with ``--vision-set`` items set in its ``perception.options``.

    The scenario's own perception keys (``perception.band``, ``polarity``,
    ``n_segments``, ``segmentation`` and its camera) stay set by
    ``--set perception.KEY=VALUE``: naming them here is refused, as in the
    scenario file.

    Parameters
    ----------
    scenario
        The scenario to fly.
    items
        ``GROUP.FIELD=VALUE`` strings.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        A bad key or value (:func:`apply_vision_set`), or one the scenario
        sets elsewhere (a :class:`~pipetrack.errors.ScenarioError`).
    """
    from pipetrack.sim.scenario import scenario_from_dict
    from pipetrack.vision import VisionOptions

    current = VisionOptions.from_flat(**dict(scenario.perception.options))
    options = apply_vision_set(current, items)
    default = VisionOptions().flat()
    data = scenario.model_dump()  # leaves out perception.options while it is empty
    data["perception"]["options"] = {k: v for k, v in options.flat().items() if v != default[k]}
    return scenario_from_dict(data, source=OPTION)
