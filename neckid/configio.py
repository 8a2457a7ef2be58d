"""Reading YAML configs: one loader, one schema decorator, one error formatter.

Every config kind (neck, twin, trajectory, train, grid, demo) is a frozen
pydantic v2 dataclass declared with :func:`schema`: unknown keys are refused,
numbers are strict (a quoted ``"1e-3"`` is a string, not a number) and the whole
file is validated when it is loaded. The dataclass form keeps
``dataclasses.replace``, ``asdict`` and ``fields`` working, and ``replace``
re-validates.

YAML 1.1, which PyYAML implements, reads ``1e-3`` (no dot) as a string; the
:class:`ConfigLoader` here resolves numbers the YAML 1.2 way, so every config
gets real numbers from one place.

Every error is one line: the file, the key path (``model.hidden[2]``), the value
and the rule, then ``(and N more)`` when pydantic found several.
"""

from __future__ import annotations

import dataclasses
import functools
import numbers
import re
import types
from pathlib import Path
from typing import Annotated, Any, Callable, Literal, TypeVar, Union, get_args, get_origin

import yaml
from pydantic import AllowInfNan, ConfigDict, Field, Strict, TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass as _pydantic_dataclass

from neckid.errors import ConfigError

__all__ = [
    "Bool",
    "ConfigLoader",
    "Float",
    "Int",
    "NonNegFloat",
    "PosFloat",
    "PosInt",
    "Str",
    "FieldError",
    "OVERRIDE",
    "apply_overrides",
    "format_validation_error",
    "overridable",
    "override_fields",
    "load_yaml",
    "load_yaml_config",
    "schema",
    "show_value",
    "validate_config",
]

T = TypeVar("T")

# -- strict scalar types: the one table every schema uses --------------------------------------
#: A finite real number; an int is accepted (YAML ``3`` for 3.0), a string is not.
Float = Annotated[float, Strict(), AllowInfNan(False)]
#: A finite number > 0.
PosFloat = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0)]
#: A finite number >= 0.
NonNegFloat = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0)]
#: An integer (not a bool, not a float, not a string).
Int = Annotated[int, Strict()]
#: An integer >= 1.
PosInt = Annotated[int, Strict(), Field(ge=1)]
#: ``true`` or ``false`` only (not ``1``, not ``"yes"``).
Bool = Annotated[bool, Strict()]
#: A string (not a number).
Str = Annotated[str, Strict()]

_CONFIG = ConfigDict(extra="forbid", validate_default=False)

#: The ``json_schema_extra`` key that marks a field as overridable from the command
#: line; its value is the option name (``"epochs"`` gives ``--epochs``).
OVERRIDE = "cli_override"


def overridable(name: str, help: str, **constraints: Any) -> Any:
    """Field metadata (inside ``Annotated``) for a field a CLI flag may override.

    ``--NAME`` gets ``help`` and the field's type and constraints; the flags are
    derived from the schema by ``neckid.cli.overrides`` (see :func:`override_fields`).
    """
    return Field(description=help, json_schema_extra={OVERRIDE: name}, **constraints)


def _override_name(info: Any) -> str | None:
    extra = getattr(info, "json_schema_extra", None)
    return extra.get(OVERRIDE) if isinstance(extra, dict) else None


def override_fields(tp: Any, prefix: str = "") -> list[tuple[str, str, Any]]:
    """``(name, key path, FieldInfo)`` of every overridable field of the schema ``tp``.

    Union members (the model kinds of a train config) are all visited, so one
    name may map to several key paths.
    """
    out: list[tuple[str, str, Any]] = []
    members = _union_members(tp)
    for member in members if members is not None else [tp]:
        fields = getattr(_unwrap(member), "__pydantic_fields__", None)
        if not fields:
            continue
        for key, info in fields.items():
            name = _override_name(info)
            if name is not None:
                out.append((name, prefix + key, info))
            out.extend(override_fields(info.annotation, f"{prefix}{key}."))
    seen: set[tuple[str, str]] = set()
    return [o for o in out if (o[0], o[1]) not in seen and not seen.add((o[0], o[1]))]


def apply_overrides(config: T, values: dict[str, Any], _path: str = "") -> T:
    """A validated copy of ``config`` with every overridable field named in ``values`` set.

    ``None`` values are skipped (a flag not given). Every field that carries the
    name is set, in whichever section of this config's variant it is. An invalid
    value is a ConfigError naming the key path (``trainer.epochs = 0: ...``).
    """
    values = {k: v for k, v in values.items() if v is not None}
    if not values:
        return config
    fields = getattr(type(config), "__pydantic_fields__", None) or {}
    changes: dict[str, Any] = {}
    for key, info in fields.items():
        name = _override_name(info)
        current = getattr(config, key)
        if name in values:
            changes[key] = values[name]
        elif getattr(type(current), "__pydantic_fields__", None):
            new = apply_overrides(current, values, f"{_path}{key}.")
            if new is not current:
                changes[key] = new
    if not changes:
        return config
    try:
        return dataclasses.replace(config, **changes)  # type: ignore[type-var]
    except ConfigError as exc:
        raise ConfigError(f"{_path}{exc}") from None


# -- the YAML loader --------------------------------------------------------------------------
class ConfigLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with YAML 1.2 floats: ``1e-3``, ``2E5``, ``-1.5e+3`` are numbers.

    YAML 1.1 requires a dot in the mantissa (``1.0e-3``), so PyYAML reads
    ``1e-3`` as the string "1e-3". The resolver below replaces the float pattern
    (keeping 1.1's ``.inf``/``.nan`` and underscores) and leaves the rest alone.
    """


_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
ConfigLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:float"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
ConfigLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def load_yaml(path: str | Path) -> Any:
    """The parsed content of a YAML config file (numbers as numbers).

    Raises:
        ConfigError: ``"<path>: cannot read (...)"``, ``"<path>: not valid YAML (...)"``
            or ``"<path>: the file is empty"`` (an empty config is an error, not defaults).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        data = yaml.load(text, Loader=ConfigLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        msg = " ".join(str(exc).split())
        raise ConfigError(f"{path}: not valid YAML ({msg})") from None
    if data is None:
        raise ConfigError(f"{path}: the file is empty (expected a mapping of config keys)")
    return data


def load_yaml_config(path: str | Path, build: Callable[[Any], T]) -> T:
    """Parse the YAML file ``path`` and pass its content to ``build``.

    ``build`` raises :class:`ConfigError` (for example from
    :func:`validate_config`); its message is prefixed with the path.
    """
    path = Path(path)
    data = load_yaml(path)
    try:
        return build(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


# -- schemas ----------------------------------------------------------------------------------
class FieldError(ValueError):
    """A cross-field rule broken inside a schema validator, naming its key.

    ``key`` is relative to the object the validator belongs to; the formatter
    prefixes the object's own path, so the message reads ``model.depth = 0: ...``.
    """

    def __init__(self, key: str, value: Any, rule: str) -> None:
        super().__init__(f"{key} = {show_value(value)}: {rule}")
        self.key, self.value, self.rule = key, value, rule
        self.text: str | None = None

    @classmethod
    def nested(cls, key: str, message: str) -> "FieldError":
        """A sub-schema's own one-line error (``alpha[0] = -1: ...``) re-rooted at ``key``."""
        err = cls(key, None, message)
        err.text = message
        ValueError.__init__(err, f"{key}.{message}")
        return err


def schema(cls: type[T]) -> type[T]:
    """Declare a config schema: a frozen pydantic dataclass with unknown keys refused.

    Constructing it directly (``Limits(payload_max_kg=-1)``) or through
    ``dataclasses.replace`` validates it too, and a failure is a
    :class:`ConfigError` in the one-line format of :func:`format_validation_error`.
    """
    dc = _pydantic_dataclass(frozen=True, config=_CONFIG)(cls)
    init = dc.__init__

    @functools.wraps(init)
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        try:
            init(self, *args, **kwargs)
        except ValidationError as exc:
            raise ConfigError(format_validation_error(exc, dc)) from None

    dc.__init__ = __init__  # type: ignore[method-assign]
    return dc


@functools.lru_cache(maxsize=None)
def _adapter(tp: Any) -> TypeAdapter:
    return TypeAdapter(tp)


def validate_config(tp: Any, data: Any) -> Any:
    """``data`` (parsed YAML) validated as the schema ``tp``; errors are one-line ConfigErrors."""
    try:
        return _adapter(tp).validate_python(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, tp)) from None


# -- the error formatter ----------------------------------------------------------------------
def show_value(value: Any, limit: int = 60) -> str:
    """A value as a user wrote it: plain numbers, quoted strings, YAML-like lists."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, numbers.Integral):
        return repr(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, str):
        text = repr(value)
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(show_value(v, limit) for v in value) + "]"
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{k}: {show_value(v, limit)}" for k, v in value.items()) + "}"
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _unwrap(tp: Any) -> Any:
    while get_origin(tp) is Annotated:
        tp = get_args(tp)[0]
    return tp


def _union_members(tp: Any) -> list[Any] | None:
    tp = _unwrap(tp)
    if get_origin(tp) in (Union, types.UnionType):
        return [m for m in get_args(tp) if m is not type(None)]
    return None


def _fields_of(tp: Any) -> dict[str, Any] | None:
    tp = _unwrap(tp)
    fields = getattr(tp, "__dataclass_fields__", None) or getattr(tp, "__pydantic_fields__", None)
    if fields is None:
        return None
    hints = getattr(tp, "__pydantic_fields__", None)
    if hints is not None:
        return {k: f.annotation for k, f in hints.items()}
    return {k: f.type for k, f in fields.items()}


def _tag_of(member: Any, key: str) -> tuple[Any, ...]:
    fields = _fields_of(member) or {}
    tp = _unwrap(fields.get(key))
    return get_args(tp) if get_origin(tp) is Literal else ()


def _discriminator_key(tp: Any) -> str | None:
    """The key whose Literal value tells the members of a tagged union apart."""
    members = _union_members(tp) or []
    if not members:
        return None
    for key in _fields_of(members[0]) or {}:
        if all(_tag_of(m, key) for m in members):
            return key
    return None


def _walk(root: Any, loc: tuple[Any, ...], unions: list[str] | None = None) -> tuple[str, Any]:
    """The user's key path for a pydantic ``loc``, and the type found at its end.

    pydantic adds a tag (``model.mlp.hidden``) for a discriminated union and a
    member label (``batch_size.int``) for a plain union; neither is a key the user
    wrote, so both are dropped. The key paths where a plain union's label was
    dropped are appended to ``unions``.
    """
    path = ""
    tp: Any = root
    items = list(loc)
    while items:
        item = items.pop(0)
        members = _union_members(tp)
        if members is not None and len(members) > 1:
            tagged = [m for m in members if _fields_of(m) is not None]
            match = None
            for m in tagged:
                for f in (_fields_of(m) or {}):
                    if item in _tag_of(m, f):
                        match = m
            if match is not None:
                tp = match
                continue
            if isinstance(item, str) and not any(item in (_fields_of(m) or {}) for m in tagged):
                # A plain union's member label: the member itself when it is a schema.
                named = [m for m in tagged if getattr(_unwrap(m), "__name__", None) == item]
                tp = named[0] if named else Any
                if unions is not None:
                    unions.append(path)
                continue
        elif members is not None and members:
            tp = members[0]
        tp = _unwrap(tp)
        if isinstance(item, int):
            path += f"[{item}]"
            args = get_args(tp)
            origin = get_origin(tp)
            if origin is tuple and args and args[-1] is not Ellipsis and item < len(args):
                tp = args[item]
            elif args:
                tp = args[0] if origin is not dict else args[-1]
            else:
                tp = Any
        else:
            path += ("." if path else "") + str(item)
            fields = _fields_of(tp)
            if fields is not None and item in fields:
                tp = fields[item]
            elif get_origin(tp) is dict or _unwrap(tp) is dict:
                tp = get_args(tp)[-1] if get_args(tp) else Any
            else:
                tp = Any
    return path, tp


def _allowed_keys(tp: Any) -> list[str]:
    members = _union_members(tp)
    if members is not None:
        keys: set[str] = set()
        for m in members:
            keys |= set(_fields_of(m) or {})
        return sorted(keys)
    return sorted(_fields_of(tp) or {})


_RULES = {
    "missing": "a required key is missing",
    "extra_forbidden": "unknown key",
    "unexpected_keyword_argument": "unknown key",
    "float_type": "expected a number",
    "int_type": "expected an integer",
    "bool_type": "expected true or false",
    "string_type": "expected a string",
    "finite_number": "expected a finite number",
    "missing_argument": "a required key is missing",
    "tuple_type": "expected a list",
    "list_type": "expected a list",
}


_MISMATCH = {"float_type", "int_type", "bool_type", "string_type", "list_type", "tuple_type",
             "dict_type", "dataclass_type", "dataclass_exact_type", "literal_error", "is_instance_of"}


def _one(err: dict[str, Any], root: Any, unions: list[str]) -> tuple[str, str]:
    """(key path, message) of one pydantic error dict; plain unions met go to ``unions``."""
    loc = tuple(err.get("loc", ()))
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    inner = ctx.get("error")
    if isinstance(inner, FieldError):
        parent, _ = _walk(root, loc, unions)
        sep = "" if inner.key.startswith("[") or not inner.key else "."
        key = f"{parent}{sep}{inner.key}" if parent else inner.key or "config"
        if inner.text is not None:
            return key, f"{key}.{inner.text}"
        return key, f"{key} = {show_value(inner.value)}: {inner.rule}"
    if kind in ("extra_forbidden", "unexpected_keyword_argument"):
        path, _ = _walk(root, loc)
        parent, ptp = _walk(root, loc[:-1])
        allowed = _allowed_keys(ptp)
        rule = "unknown key" + (f" (allowed: {', '.join(allowed)})" if allowed else "")
        return path, f"{path} = {show_value(err.get('input'))}: {rule}"
    if kind == "missing" and loc and isinstance(loc[-1], int):
        # A fixed-length tuple given too few items: name the list, not the slot.
        parent, ptp = _walk(root, loc[:-1])
        n = len(get_args(_unwrap(ptp))) or "more"
        what = "numbers" if all(_unwrap(a) in (float, int) for a in get_args(_unwrap(ptp))) else "items"
        return parent, f"{parent or 'config'} = {show_value(err.get('input'))}: expected {n} {what}"
    path, tp = _walk(root, loc, unions)
    label = path or "config"
    if kind == "too_long" and get_origin(_unwrap(tp)) is tuple:
        args = get_args(_unwrap(tp))
        what = "numbers" if all(_unwrap(a) in (float, int) for a in args) else "items"
        return path, f"{label} = {show_value(err.get('input'))}: expected {len(args)} {what}"
    if kind in ("missing", "missing_argument"):
        return path, f"{label}: a required key is missing"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        tag = _discriminator_key(tp) or ctx.get("discriminator", "").strip("'")
        key = f"{path}.{tag}" if path else tag
        if kind == "union_tag_not_found":
            return key, f"{key}: a required key is missing"
        return key, f"{key} = {show_value(ctx.get('tag'))}: expected one of {ctx.get('expected_tags')}"
    msg = _RULES.get(kind) or str(err.get("msg", kind))
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if msg.startswith("Input should be "):
        msg = "must be " + msg[len("Input should be "):]
    if kind.startswith(("dataclass_", "model_", "dict_")) and "type" in kind:
        msg = "expected a mapping"
    return path, f"{label} = {show_value(err.get('input'))}: {msg}"


def format_validation_error(exc: ValidationError, root: Any) -> str:
    """One line for a pydantic ``ValidationError`` of the schema ``root``.

    The first error (key path, value, rule), then ``(and N more)``. A plain union
    (``batch_size: 200 | full``) reports one error per member: where one member
    matched the value's shape and failed on its content, only its errors are
    kept; where none did, the rules are joined with "or" into one error.
    """
    entries = []
    for err in exc.errors():
        unions: list[str] = []
        key, msg = _one(err, root, unions)
        entries.append((key, msg, unions[-1] if unions else None, err.get("type") in _MISMATCH))
    # A member "matched" when its error lies deeper than the union or is about content.
    content = {u for key, _, u, mismatch in entries
               if u is not None and (key != u or not mismatch)}
    entries = [e for e in entries if not (e[2] in content and e[3] and e[0] == e[2])]
    grouped: dict[str, list[str]] = {}
    for key, msg, _, _ in entries:
        grouped.setdefault(key, []).append(msg)
    msgs = next(iter(grouped.values()))
    text = msgs[0]
    if len(msgs) > 1:
        head = msgs[0][: len(msgs[0]) - len(_rule(msgs[0]))]
        rules = list(dict.fromkeys(_rule(m) for m in msgs))
        if all(r.startswith("expected ") for r in rules):
            rules = [rules[0]] + [r[len("expected "):] for r in rules[1:]]
        text = head + (", ".join(rules[:-1]) + " or " + rules[-1])
    more = len(grouped) - 1
    return text + (f" (and {more} more)" if more else "")


def _rule(msg: str) -> str:
    """The rule part of ``"key = value: rule"`` (the text after the last ': ' that
    follows the value; values may contain ': ' themselves)."""
    for rule in (r for r in _RULES.values()):
        if msg.endswith(": " + rule):
            return rule
    return msg.rsplit(": ", 1)[-1]
