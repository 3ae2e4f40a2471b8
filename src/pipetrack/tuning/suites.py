"""Suites of scenarios for tuning and validation: named ones and suite TOML files.

A :class:`Suite` is a tuple of scenarios (each with its own seed: the
missions are deterministic) and a weight per scenario for the cost.

Named suites
------------
Built with :func:`pipetrack.sim.random_scenarios` from fixed seeds, so
everyone gets the same scenarios. Training and validation suites use
different seeds, hence different layouts, seabeds and water; the pairs are
checked to share no pipe layout (:func:`check_disjoint`).

============== ========= ===================================================
name           scenarios what
============== ========= ===================================================
``paper``      1         the paper's Tables 1-2 layout (``builtin_scenario("paper")``)
``tiny``       2         a straight pipe and a bend, 2 images each (tests)
``small``      1 + 8     ``paper`` and 8 random scenarios (quick runs, benchmark)
``train``      1 + 248   ``paper`` (weight 4) and 248 random scenarios
``train-select`` 120     other random scenarios: the selection suite of ``train``
``holdout``    200       held-out random scenarios (validation of ``train``)
``holdout-full`` 200     the same 200 at the default 640 x 480 image size
``builtin``    7         every built-in scenario
============== ========= ===================================================

Random scenarios: straight pipes at up to +-45 deg, bends, S-curves and
gaps, Jerlov water types I, III, 3C and 5C, 20 % dim scenes, pale, dark and
weedy pipes, on 7 m x 3 m envelopes (wide enough that no pipe leaves the
side of the envelope within the 3 m run); the image size is 160 x 120 for the
tuning and validation suites (a mission is then ~4x cheaper; perception's
features are fractions of the image, so a system tuned at one size works at
another: compare ``holdout`` and ``holdout-full``).

Suite files
-----------
A TOML file::

    name = "my-rov"
    description = "our ROV: slower turns, camera 1 m up, green coastal water"
    validation = "my-rov-validation.toml"   # a named suite or a file (relative to this one)
    selection = "my-rov-selection.toml"     # optional: picks the result among generations

    [override]                      # dotted scenario keys applied to every scenario
    "vehicle.max_turn_deg_per_step" = 30.0
    "camera.height_m" = 1.0

    [[random]]                      # draws from pipetrack.sim.random_scenarios
    n = 40
    seed = 7
    kinds = ["straight", "bend", "s-curve", "gap"]
    water = ["3C", "5C"]
    dim_fraction = 0.2
    max_angle_deg = 30.0
    image_size_px = [160, 120]
    weight = 1.0

    [[builtin]]                     # a built-in scenario
    name = "paper"
    weight = 4.0

    [[scenario]]                    # a scenario file (relative to this one)
    path = "site-survey.toml"
    weight = 2.0

Each ``[[random]]``, ``[[builtin]]`` and ``[[scenario]]`` entry may have its
own ``[...override]`` table too (applied after the suite-wide one).
Unknown keys are errors naming the file and key.
"""

from __future__ import annotations

import hashlib
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipetrack import _checks
from pipetrack.errors import ConfigError, PipetrackError
from pipetrack.sim import Scenario, builtin_scenario, load_scenario, random_scenarios
from pipetrack.sim.scenario import BUILTIN_SCENARIOS

__all__ = [
    "DEFAULT_VALIDATION",
    "SUITE_NAMES",
    "Suite",
    "SuiteError",
    "check_disjoint",
    "layout_key",
    "load_suite",
    "named_suite",
    "resolve_suite",
    "selection_suite_for",
    "validation_suite_for",
]

SUITE_IMAGE_PX = (160, 120)
SUITE_WATER = ("I", "III", "3C", "5C")
#: Envelope of the random suites: wide enough that a pipe at 45 deg (or a
#: bend) stays inside it over the 3 m run, so no mission ends because the pipe
#: was cut at the envelope's side.
SUITE_ENVELOPE_M = (7.0, 3.0)


class SuiteError(ConfigError):
    """A suite name or suite file is invalid (names the file and key)."""


@dataclass(frozen=True, eq=False)
class Suite:
    """Scenarios to fly, each with a weight in the cost.

    Attributes
    ----------
    name
        Suite name.
    scenarios
        The scenarios (each mission runs with its scenario's seed).
    weights
        One weight >= 0 per scenario (not all 0).
    description
        One line.
    source
        The named suite or the file it came from.
    validation
        Name or path of the suite that validates this one, if it says.
    selection
        Name or path of the suite that selects the result of a closed-loop
        run on this one among its generations (early stopping, see
        :mod:`pipetrack.tuning.cmaes`), if it says.
    """

    name: str
    scenarios: tuple[Scenario, ...]
    weights: tuple[float, ...]
    description: str = ""
    source: str = ""
    validation: str | None = field(default=None)
    selection: str | None = field(default=None)

    def __post_init__(self) -> None:
        if not self.scenarios:
            raise SuiteError(f"suite {self.name!r}: has no scenarios")
        if len(self.weights) != len(self.scenarios):
            raise SuiteError(
                f"suite {self.name!r}: {len(self.weights)} weights for "
                f"{len(self.scenarios)} scenarios"
            )
        if any(not w >= 0.0 for w in self.weights) or sum(self.weights) <= 0.0:
            _checks.fail(
                f"suite {self.name!r}: weights",
                "numbers >= 0, not all 0",
                self.weights,
                error=SuiteError,
            )

    def __len__(self) -> int:
        return len(self.scenarios)

    def fingerprint(self) -> str:
        """SHA-256 of every scenario (all fields) and weight: equal iff the same suite."""
        h = hashlib.sha256()
        for sc, w in zip(self.scenarios, self.weights, strict=True):
            h.update(sc.model_dump_json().encode("utf-8"))
            h.update(f"|{w!r}|".encode())
        return h.hexdigest()

    def settings(self) -> dict[str, Any]:
        """JSON-ready identity of the suite."""
        return {
            "name": self.name,
            "source": self.source,
            "scenarios": len(self.scenarios),
            "sha256": self.fingerprint(),
        }

    def subset(self, n: int) -> Suite:
        """The first ``n`` scenarios (same weights), e.g. for a quick check."""
        return Suite(
            f"{self.name}[:{n}]",
            self.scenarios[:n],
            self.weights[:n],
            self.description,
            self.source,
            self.validation,
            self.selection,
        )


def _random(
    n: int,
    seed: int,
    *,
    prefix: str,
    size: tuple[int, int] = SUITE_IMAGE_PX,
    kinds: Sequence[str] = ("straight", "bend", "s-curve", "gap"),
    max_images: int | None = None,
) -> list[Scenario]:
    return random_scenarios(
        n,
        seed=seed,
        kinds=tuple(kinds),
        water=SUITE_WATER,
        dim_fraction=0.2,
        max_angle_deg=45.0,
        width_m=SUITE_ENVELOPE_M[0],
        length_m=SUITE_ENVELOPE_M[1],
        image_size_px=size,
        max_images=max_images,
        name_prefix=prefix,
    )


def _paper() -> list[Scenario]:
    return [builtin_scenario("paper")]


def _suite_tiny() -> Suite:
    sc = _random(2, 11, prefix="tiny", kinds=("straight", "bend"), max_images=2)
    return Suite(
        "tiny", tuple(sc), (1.0, 1.0), "2 short random missions (tests)", "named", "tiny-holdout"
    )


def _suite_tiny_holdout() -> Suite:
    sc = _random(2, 12, prefix="tiny-holdout", kinds=("straight", "bend"), max_images=2)
    return Suite("tiny-holdout", tuple(sc), (1.0, 1.0), "validation of tiny", "named")


def _suite_small() -> Suite:
    sc = _paper() + _random(8, 21, prefix="small")
    return Suite(
        "small",
        tuple(sc),
        (2.0,) + (1.0,) * 8,
        "paper + 8 random missions",
        "named",
        "small-holdout",
    )


def _suite_small_holdout() -> Suite:
    sc = _random(24, 22, prefix="small-holdout")
    return Suite("small-holdout", tuple(sc), (1.0,) * 24, "validation of small", "named")


def _suite_train() -> Suite:
    sc = _paper() + _random(48, 101, prefix="train") + _random(200, 404, prefix="train")
    return Suite(
        "train",
        tuple(sc),
        (4.0,) + (1.0,) * 248,
        "paper (weight 4) + 248 random missions",
        "named",
        "holdout",
        "train-select",
    )


def _suite_train_select() -> Suite:
    sc = _random(120, 303, prefix="train-select")
    return Suite("train-select", tuple(sc), (1.0,) * 120, "selection suite of train", "named")


def _suite_holdout() -> Suite:
    sc = _random(200, 202, prefix="holdout")
    return Suite(
        "holdout", tuple(sc), (1.0,) * 200, "200 held-out random missions at 160 x 120", "named"
    )


def _suite_holdout_full() -> Suite:
    sc = _random(200, 202, prefix="holdout", size=(640, 480))
    return Suite(
        "holdout-full", tuple(sc), (1.0,) * 200, "the 200 held-out missions at 640 x 480", "named"
    )


def _suite_paper() -> Suite:
    return Suite(
        "paper", tuple(_paper()), (1.0,), "the paper's Tables 1-2 layout", "named", "holdout"
    )


def _suite_builtin() -> Suite:
    sc = [builtin_scenario(n) for n in BUILTIN_SCENARIOS]
    return Suite(
        "builtin", tuple(sc), (1.0,) * len(sc), "every built-in scenario", "named", "holdout"
    )


_NAMED: dict[str, Callable[[], Suite]] = {
    "paper": _suite_paper,
    "tiny": _suite_tiny,
    "tiny-holdout": _suite_tiny_holdout,
    "small": _suite_small,
    "small-holdout": _suite_small_holdout,
    "train": _suite_train,
    "train-select": _suite_train_select,
    "holdout": _suite_holdout,
    "holdout-full": _suite_holdout_full,
    "builtin": _suite_builtin,
}

#: Names accepted by :func:`named_suite`.
SUITE_NAMES: tuple[str, ...] = tuple(_NAMED)

#: The validation suite of each named training suite.
DEFAULT_VALIDATION: dict[str, str] = {
    "paper": "holdout",
    "tiny": "tiny-holdout",
    "small": "small-holdout",
    "train": "holdout",
    "builtin": "holdout",
}


def named_suite(name: str) -> Suite:
    """A named suite (table in the module docstring).

    Parameters
    ----------
    name
        One of :data:`SUITE_NAMES`.

    Returns
    -------
    Suite

    Raises
    ------
    SuiteError
        Unknown name.
    """
    try:
        factory = _NAMED[name]
    except KeyError:
        expected = f"one of {', '.join(SUITE_NAMES)} or a suite TOML file"
        _checks.fail("suite", expected, name, error=SuiteError)
    return factory()


# ---------------------------------------------------------------------------
# Suite files
# ---------------------------------------------------------------------------

_TOP_KEYS = {
    "name",
    "description",
    "validation",
    "selection",
    "override",
    "random",
    "builtin",
    "scenario",
}
#: A ``[[random]]`` table's keys handed to :func:`random_scenarios` as they are.
_RANDOM_PASSED = (
    "kinds",
    "water",
    "dim_fraction",
    "appearances",
    "max_angle_deg",
    "max_offset_m",
    "length_m",
    "width_m",
    "max_images",
)
_RANDOM_KEYS = {"n", "seed", "image_size_px", "weight", "override", "name_prefix", *_RANDOM_PASSED}
_BUILTIN_KEYS = {"name", "weight", "override", "seed"}
_SCENARIO_KEYS = {"path", "weight", "override", "seed"}
_ENTRY_KEYS = {"random": _RANDOM_KEYS, "builtin": _BUILTIN_KEYS, "scenario": _SCENARIO_KEYS}


def _unknown(table: Mapping[str, Any], allowed: set[str], where: str) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise SuiteError(
            f"{where}: unknown key(s) {', '.join(extra)}; expected some of "
            f"{', '.join(sorted(allowed))}"
        )


def _apply(sc: Scenario, overrides: Sequence[Mapping[str, Any]], where: str) -> Scenario:
    for ov in overrides:
        if not isinstance(ov, Mapping):
            raise SuiteError(f"{where}: override must be a table of dotted scenario keys")
        if ov:
            try:
                sc = sc.updated(dict(ov))
            except PipetrackError as exc:
                raise SuiteError(f"{where}: override: {exc}") from None
    return sc


def _weight(entry: Mapping[str, Any], where: str) -> float:
    return _checks.number(
        f"{where}: key 'weight'", entry.get("weight", 1.0), low=0, error=SuiteError
    )


def load_suite(path: str | Path) -> Suite:
    """Load a suite TOML file (format in the module docstring).

    Parameters
    ----------
    path
        The file; paths inside it are relative to its folder.

    Returns
    -------
    Suite

    Raises
    ------
    SuiteError
        Missing file, TOML syntax, unknown keys, bad values, no scenario; the
        message names the file and the key (``random[0].n`` style).
    """
    p = Path(path)
    data = _read_toml(p)
    _unknown(data, _TOP_KEYS, str(p))
    name = data.get("name", p.stem)
    if not isinstance(name, str) or not name:
        _checks.fail(f"{p}: key 'name'", "a non-empty string", name, error=SuiteError)
    common = data.get("override", {})
    pairs: list[tuple[Scenario, float]] = []
    for key, entry_scenarios in _ENTRY_KINDS:
        for i, entry in enumerate(_entries(data, key, p)):
            where = f"{p}: {key}[{i}]"
            _unknown(entry, _ENTRY_KEYS[key], where)
            overrides = [common, entry.get("override", {})]
            pairs += entry_scenarios(entry, _Entry(where, overrides, p.parent, f"{name}-r{i}"))
    if not pairs:
        raise SuiteError(f"{p}: no scenarios; expected [[random]], [[builtin]] or [[scenario]]")
    named = _references(data, p)
    return Suite(
        name,
        tuple(sc for sc, _ in pairs),
        tuple(w for _, w in pairs),
        str(data.get("description", "")),
        str(p),
        named["validation"],
        named["selection"],
    )


def _read_toml(p: Path) -> dict[str, Any]:
    """The parsed suite file."""
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SuiteError(f"{p}: suite file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SuiteError(f"{p}: cannot read suite file: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SuiteError(f"{p}: TOML syntax error: {exc}") from None


def _entries(data: Mapping[str, Any], key: str, p: Path) -> list[Mapping[str, Any]]:
    """The ``[[key]]`` tables of a suite file."""
    value = data.get(key, [])
    if not isinstance(value, list) or not all(isinstance(e, Mapping) for e in value):
        raise SuiteError(f"{p}: key {key!r}: expected an array of tables [[{key}]]")
    return value


@dataclass(frozen=True, slots=True)
class _Entry:
    """Where a ``[[random]]``, ``[[builtin]]`` or ``[[scenario]]`` table sits in its file."""

    where: str  # "file: key[i]", for messages
    overrides: list[Any]  # the file's [override] table, then the entry's
    folder: Path  # the file's folder (relative paths start there)
    default_prefix: str  # a random table's scenario names without name_prefix


def _random_entry(entry: Mapping[str, Any], at: _Entry) -> list[tuple[Scenario, float]]:
    """The scenarios a ``[[random]]`` table draws, overridden, with its weight."""
    for req in ("n", "seed"):
        if req not in entry:
            raise SuiteError(f"{at.where}: missing key {req!r}")
    kwargs: dict[str, Any] = {k: entry[k] for k in _RANDOM_PASSED if k in entry}
    kwargs.setdefault("water", SUITE_WATER)
    size = entry.get("image_size_px", list(SUITE_IMAGE_PX))
    try:
        drawn = random_scenarios(
            int(entry["n"]),
            seed=int(entry["seed"]),
            image_size_px=(int(size[0]), int(size[1])),
            name_prefix=str(entry.get("name_prefix", at.default_prefix)),
            **kwargs,
        )
    except (PipetrackError, TypeError, ValueError, IndexError) as exc:
        raise SuiteError(f"{at.where}: {exc}") from None
    w = _weight(entry, at.where)
    return [(_apply(sc, at.overrides, at.where), w) for sc in drawn]


def _builtin_entry(entry: Mapping[str, Any], at: _Entry) -> list[tuple[Scenario, float]]:
    """The scenario a ``[[builtin]]`` table names, reseeded and overridden, with its weight."""
    bname = entry.get("name")
    _checks.choice(
        f"{at.where}: key 'name'",
        bname,
        BUILTIN_SCENARIOS,
        expected="one of " + ", ".join(BUILTIN_SCENARIOS),
        error=SuiteError,
    )
    sc = builtin_scenario(str(bname))
    if "seed" in entry:
        sc = _apply(sc, [{"seed": entry["seed"]}], at.where)
    sc = _apply(sc, at.overrides, at.where)
    return [(sc, _weight(entry, at.where))]


def _scenario_entry(entry: Mapping[str, Any], at: _Entry) -> list[tuple[Scenario, float]]:
    """The scenario file a ``[[scenario]]`` table names, reseeded, overridden, weighted."""
    if "path" not in entry:
        raise SuiteError(f"{at.where}: missing key 'path'")
    sp = Path(str(entry["path"]))
    if not sp.is_absolute():
        sp = at.folder / sp
    try:
        sc = load_scenario(sp)
    except PipetrackError as exc:
        raise SuiteError(f"{at.where}: {exc}") from None
    if "seed" in entry:
        sc = _apply(sc, [{"seed": entry["seed"]}], at.where)
    sc = _apply(sc, at.overrides, at.where)
    return [(sc, _weight(entry, at.where))]


_ENTRY_KINDS = (
    ("random", _random_entry),
    ("builtin", _builtin_entry),
    ("scenario", _scenario_entry),
)


def _references(data: Mapping[str, Any], p: Path) -> dict[str, str | None]:
    """The ``validation`` and ``selection`` suites a file names (a path relative to its folder)."""
    named: dict[str, str | None] = {}
    for key in ("validation", "selection"):
        ref = data.get(key)
        if ref is not None:
            if not isinstance(ref, str):
                raise SuiteError(f"{p}: key {key!r}: expected a suite name or file path")
            if ref not in _NAMED and not Path(ref).is_absolute():
                ref = str(p.parent / ref)
        named[key] = ref
    return named


def resolve_suite(name_or_path: str | Path) -> Suite:
    """A named suite, or a suite TOML file if the argument is not a suite name.

    Parameters
    ----------
    name_or_path
        A name from :data:`SUITE_NAMES` or a path.

    Returns
    -------
    Suite
    """
    text = str(name_or_path)
    if text in _NAMED:
        return named_suite(text)
    p = Path(text)
    if p.suffix.lower() == ".toml" or p.exists():
        return load_suite(p)
    raise SuiteError(
        f"suite: {text!r} is neither a suite name ({', '.join(SUITE_NAMES)}) nor a file"
    )


def validation_suite_for(train: Suite) -> Suite:
    """The validation suite a training suite names (``holdout`` if it names none).

    Parameters
    ----------
    train
        The training suite.

    Returns
    -------
    Suite
        Its validation suite.
    """
    name = train.validation or DEFAULT_VALIDATION.get(train.name, "holdout")
    return resolve_suite(name)


def selection_suite_for(train: Suite) -> Suite | None:
    """The selection suite a training suite names, or None (``train``: ``train-select``).

    Parameters
    ----------
    train
        The training suite.

    Returns
    -------
    Suite or None
        Its selection suite.
    """
    return None if train.selection is None else resolve_suite(train.selection)


def layout_key(scenario: Scenario) -> tuple[tuple[float, float], ...]:
    """The pipe layout of a scenario (centreline points to 1 mm), for disjointness checks."""
    return tuple((round(x, 3), round(y, 3)) for x, y in scenario.pipeline.points_m)


def check_disjoint(train: Suite, validation: Suite) -> None:
    """Raise if the validation suite shares a layout or a seed with the training suite.

    Parameters
    ----------
    train, validation
        The suites.

    Raises
    ------
    SuiteError
        Naming the first shared scenario.
    """
    layouts = {layout_key(s): s.name for s in train.scenarios}
    seeds = {(s.seed, s.name) for s in train.scenarios}
    train_seeds = {s for s, _ in seeds}
    for s in validation.scenarios:
        shared = layouts.get(layout_key(s))
        if shared is not None:
            raise SuiteError(
                f"validation suite {validation.name!r} is not held out: scenario {s.name!r} "
                f"has the pipe layout of training scenario {shared!r}"
            )
        if s.seed in train_seeds:
            raise SuiteError(
                f"validation suite {validation.name!r} is not held out: scenario {s.name!r} "
                f"uses seed {s.seed}, which the training suite {train.name!r} uses too"
            )
