"""From a YAML file to a validated :class:`Config`: bounded reading with unique keys, ``--set``
overrides, validation, and the one-line error message ``file:LINE: field.path: problem``."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from fricctl.errors import ConfigError
from fricctl.experiment.config.models import Config
from fricctl.experiment.config.plant import CartPolePlant
from fricctl.experiment.controllers import registry as controllers
from fricctl.experiment.config.suggest import allowed_keys, did_you_mean, kinds_with_key, literal_choices


def _field_path(loc) -> list:
    """The user's field path: drop the union tag pydantic inserts after plant/controller/compensator
    (only there — a user's unknown key may well be spelt 'none' or 'lqr')."""
    loc = list(loc)
    if len(loc) > 1 and loc[0] == "compensator" and loc[1] in ("one", "list"):
        del loc[1]  # the one-or-list tag of the compensator (a mapping or a stack)
        j = 2 if len(loc) > 1 and isinstance(loc[1], int) else 1  # the kind tag, after a list index
        if len(loc) > j + 1 and loc[j] in _UNION_TAGS:
            del loc[j]
        return loc
    if len(loc) > 1 and loc[0] in ("plant", "controller", "compensator") and loc[1] in _UNION_TAGS:
        del loc[1]
    return loc


def _loc(err: dict) -> str:
    return ".".join(str(p) for p in _field_path(err["loc"]))


def _union_tags() -> set[str]:
    """The ``kind:`` tags of the tagged sections (pydantic puts the tag into an error's location)."""
    from fricctl.experiment.config.suggest import _models_of

    return {m.model_fields["kind"].default for name in ("plant", "controller", "compensator")
            for m in _models_of(Config.model_fields[name].annotation) if "kind" in m.model_fields}


_UNION_TAGS = _union_tags()


def line_of(node, path: list) -> int | None:
    """Line (1-based) of the YAML node at ``path`` in a composed document, if it exists."""
    line = None
    for key in path:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if k.value == str(key):
                    line = k.start_mark.line + 1
                    node = v
                    break
            else:
                return line
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
            line = node.start_mark.line + 1
        else:
            return line
    return line


def format_validation_error(exc: ValidationError, source: str, text: str | None = None, prefix: tuple = ()) -> str:
    """One line: ``source:LINE: field.path: problem`` for the first error (+ count of others).

    ``prefix`` is where the config sits inside the YAML document ``text`` (a sweep's ``("base_config",)``):
    the line is looked up there and the field path shown from the document's top.
    """
    errs = exc.errors(include_url=False)
    e = errs[0]
    pre = "".join(f"{p}." for p in prefix)
    loc = pre + (_loc(e) or "(top level)")
    msg = e["msg"].removeprefix("Value error, ")
    ctx = e.get("ctx") or {}
    if e["type"] == "extra_forbidden":
        hint = did_you_mean(e["loc"][-1], allowed_keys(Config, e["loc"]))
        others = kinds_with_key(Config, e["loc"])
        if others and not hint:
            msg = f"unknown key for kind {e['loc'][-2]!r} (it is a field of kind {' or '.join(map(repr, others))})"
        else:
            msg = f"unknown key{hint or ' (check the spelling; see `fricctl schema`)'}"
    if e["type"] == "union_tag_invalid":
        msg = (f"kind {ctx.get('tag')!r} is not one of {ctx.get('expected_tags', '')}"
               + did_you_mean(ctx.get("tag"), literal_choices(ctx.get("expected_tags", ""))))
    if e["type"] == "literal_error" and isinstance(e.get("input"), str):
        msg += did_you_mean(e["input"], literal_choices(ctx.get("expected", "")))
    where = source
    if text is not None:
        try:
            node = yaml.compose(text)
            path = [*prefix, *_field_path(e["loc"])]
            ln = line_of(node, path) if node is not None else None
            if ln:
                where = f"{source}:{ln}"
        except yaml.YAMLError:
            pass
    others = [pre + (_loc(x) or "(top level)") for x in errs[1:]]
    more = f" (also invalid: {', '.join(others[:5])}{', …' if len(others) > 5 else ''})" if others else ""
    if not _loc(e):  # a cross-section check: its message starts with the field it is about
        return f"{where}: {pre}{msg}{more}"
    return f"{where}: {loc}: {msg}{more}"


def set_dotted(data: dict, dotted: str, value: Any, what: str = "--set ") -> dict:
    """Return a copy of ``data`` with ``a.b.c = value`` (intermediate mappings created).

    A whole-number key indexes a list: ``compensator.1.gain`` is the ``gain`` of the second entry of a
    compensator stack; an index outside the list is a one-line ConfigError. ``what`` names the
    override in the message (``--set ``, or a sweep's ``file: axes.``).
    """
    out = copy.deepcopy(data)
    keys = dotted.split(".")
    if not all(keys):
        raise ConfigError(f"{what}{dotted}: empty key in dotted path")
    cur = out
    for depth, k in enumerate(keys):
        last = depth == len(keys) - 1
        if isinstance(cur, list):
            at = ".".join(keys[:depth])
            if not k.isdigit():
                raise ConfigError(f"{what}{dotted}: '{at}' is a list of {len(cur)} entries; give an index "
                                  f"0–{len(cur) - 1} before '{k}'" if cur else f"{what}{dotted}: '{at}' is an empty list")
            i = int(k)
            if i >= len(cur):
                raise ConfigError(f"{what}{dotted}: index {i} is out of range: '{at}' has {len(cur)} "
                                  f"entr{'y' if len(cur) == 1 else 'ies'} (0–{len(cur) - 1})")
            k = i
        if last:
            cur[k] = value
            break
        nxt = cur[k] if isinstance(cur, list) else cur.get(k)
        if nxt is None:
            nxt = {}
            cur[k] = nxt
        if not isinstance(nxt, (dict, list)):
            raise ConfigError(f"{what}{dotted}: '{keys[depth]}' is not a mapping")
        cur = nxt
    return out


def parse_set(expr: str) -> tuple[str, Any]:
    """Parse ``dotted.key=value`` (value as YAML: numbers, lists, strings)."""
    if "=" not in expr:
        raise ConfigError(f"--set {expr!r}: expected dotted.key=value")
    key, raw = expr.split("=", 1)
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


MAX_CONFIG_BYTES = 16 * 2**20


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last silently)."""


def _construct_unique_mapping(loader, node, deep=False):
    seen: dict = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            continue  # PyYAML reports unhashable keys itself
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first given on line {seen[key] + 1})", key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def read_yaml(path: str | Path) -> tuple[dict, str]:
    """Read a YAML mapping; raise ConfigError with a one-line message on any problem."""
    path = Path(path)
    try:  # bounded read: `fricctl validate /dev/zero` (or a runaway generated file) must not eat the memory
        with open(path, "rb") as fh:
            raw = fh.read(MAX_CONFIG_BYTES + 1)
        if len(raw) > MAX_CONFIG_BYTES:
            raise ConfigError(f"{path}: too large for a config file (over {MAX_CONFIG_BYTES // 2**20} MiB)")
        text = raw.decode("utf-8").replace("\r\n", "\n")
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a config file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({type(exc).__name__}: {exc})") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else str(path)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{where}: malformed YAML: {problem}") from None
    except RecursionError:
        raise ConfigError(f"{path}: malformed YAML: nested too deeply") from None
    if data is None:
        raise ConfigError(f"{path}: empty config (expected a mapping of fields)")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of fields, got {type(data).__name__}")
    return data, text


def validate(data: dict, source: str = "<config>", text: str | None = None, prefix: tuple = ()) -> Config:
    """Validate a mapping into a :class:`Config` (ConfigError on failure); ``prefix``: see :func:`format_validation_error`."""
    try:
        cfg = Config.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source, text, prefix)) from None
    except (RecursionError, OverflowError, TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: invalid config ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None
    _check_bools(data, cfg, source, text, prefix)
    _check_design(cfg, source)
    return cfg


def _bool_leaves(data, path=()):
    """(path, value) of every true/false in a raw mapping (lists included)."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _bool_leaves(v, path + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _bool_leaves(v, path + (i,))
    elif isinstance(data, bool):
        yield path, data


def _check_bools(data: dict, cfg: Config, source: str, text: str | None, prefix: tuple) -> None:
    """Refuse a true/false given for a number (``M: true`` would be read as 1.0): pydantic's lax mode
    turns it into one, so the validated value at the same place is compared with the raw one."""
    for path, raw in _bool_leaves(data):
        cur = cfg
        for key in path:
            if isinstance(key, int):
                cur = cur[key] if isinstance(cur, (list, tuple)) and key < len(cur) else None
            else:
                cur = getattr(cur, str(key), None) if not isinstance(cur, dict) else cur.get(key)
            if cur is None:
                break
        if cur is None or isinstance(cur, bool) or not isinstance(cur, (int, float)):
            continue
        dotted = ".".join(map(str, path))
        node = None
        if text:
            try:
                node = yaml.compose(text)
            except yaml.YAMLError:
                node = None
        ln = line_of(node, [str(p) for p in (*prefix, *path)]) if node is not None else None
        where = f"{source}:{ln}" if ln else source
        raise ConfigError(f"{where}: {dotted}: {str(raw).lower()} is not a number (give a number)")


def _check_design(cfg: Config, source: str) -> None:
    """Cross-field checks that need the physics (design model must be differentiable)."""
    c = cfg.controller
    if not controllers.get(c.kind).feedback or not isinstance(cfg.plant, CartPolePlant):
        return
    d = c.design
    law = cfg.plant.friction.law
    if d.model == "augmented" and law.design_refused:
        raise ConfigError(f"{source}: controller.design.model: {law.design_refused}")
    need = law.design_needs()  # (smoothing field, what it must be) the model's augmented design needs
    if d.model == "augmented" and need is not None and getattr(d.smoothing, need[0]) == "exact":
        raise ConfigError(f"{source}: controller.design.smoothing.{need[0]}: augmented design of the {law.name} model "
                          f"needs {need[1]}")


def load_config(path: str | Path, overrides: list[str] | None = None, strict: bool = False,
                warn=None) -> tuple[Config, dict]:
    """Load, override (``--set``) and validate a YAML config. Returns (config, raw mapping).

    Options that change nothing (:func:`~fricctl.experiment.config.noop.ineffective_options`) go to
    ``warn`` (one line each, ``file: field: why``); with ``strict`` the first is a ConfigError.
    """
    data, text = read_yaml(path)
    file_text = text
    for expr in overrides or []:
        try:
            key, value = parse_set(expr)
            data = set_dotted(data, key, value)
        except ConfigError as exc:  # name the file too: the override may clash with it
            raise ConfigError(f"{path}: {exc}") from None
        except RecursionError:
            raise ConfigError(f"{path}: --set {expr.split('=', 1)[0].strip()}: value nested too deeply") from None
        text = None  # line numbers refer to the file, not the overridden mapping
    if "name" not in data:
        data = {**data, "name": Path(path).stem}
    try:
        cfg = validate(data, str(path), text)
    except ConfigError as exc:  # a field an override set: blame the --set, not the file
        msg = str(exc)
        for expr in reversed(overrides or []):
            key = expr.split("=", 1)[0].strip()
            head = f"{path}: {key}"
            if msg.startswith(head) and msg[len(head):len(head) + 1] in (":", "."):
                raise ConfigError(f"{path}: --set {key}{msg[len(head):]}") from None
        raise
    check_ineffective(cfg, data, str(path), strict, warn, places=[(str(path), file_text, ())],
                      overrides=overrides or ())
    return cfg, data


def warning_place(line: str, source: str, places=(), overrides=()) -> str:
    """``line`` (``field.path: why``) prefixed with where the field is given: ``--set KEY`` when an override
    set it, else ``FILE:LINE`` of the first of ``places`` — (file, YAML text, path prefix) triples — whose
    text has the field, else ``source``."""
    field = line.split(": ", 1)[0]
    keys = [expr.split("=", 1)[0].strip() for expr in overrides]
    for key in reversed(keys):  # the override sets the field itself, or a mapping holding it
        if field == key:
            return f"{source}: --set {line}"
        if field.startswith(key + "."):
            return f"{source}: --set {key}: {line}"
    ln = file_line(field.split("."), places)
    if ln:
        return f"{ln}: {line}"
    for key in reversed(keys):  # only a key inside the field was given, by an override
        if key.startswith(field + "."):
            return f"{source}: --set {key}: {line}"
    return f"{source}: {line}"


def file_line(path: list, places=()) -> str:
    """``FILE:LINE`` of the key at ``path`` (list entries as digits) in the first of ``places`` — (file,
    YAML text, path prefix) triples — that holds it; ``""`` when none does."""
    path = [int(k) if isinstance(k, str) and k.isdigit() else k for k in path]
    for src, text, prefix in places:
        if not text:
            continue
        try:
            node = yaml.compose(text)
        except yaml.YAMLError:
            continue
        full = list(prefix) + path
        if _has(node, full):
            return f"{src}:{line_of(node, full)}"
    return ""


def _has(node, path) -> bool:
    """Whether the composed YAML ``node`` holds every key of ``path``."""
    for key in path:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if k.value == str(key):
                    node = v
                    break
            else:
                return False
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
        else:
            return False
    return True


def check_ineffective(cfg: Config, raw: dict, source: str, strict: bool = False, warn=None, *,
                      places=(), overrides=(), place=None) -> list[str]:
    """Warn (``warn(line)``) about the options of ``raw`` that change nothing, each with the place it is given
    (:func:`warning_place`: ``FILE:LINE``, ``--set KEY``; ``place(line)``: another lookup, e.g. a sweep's);
    ``strict``: raise on the first."""
    from fricctl.experiment.config.noop import ineffective_options

    place = place or (lambda w: warning_place(w, source, places, overrides))
    found = [place(w) for w in ineffective_options(cfg, raw)]
    if found and strict:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise ConfigError(f"{found[0]}{more} [--strict: options that change nothing are errors]")
    for w in found:
        if warn is not None:
            warn(w)
    return found


def resolved_yaml(cfg: Config) -> str:
    """The fully resolved config (every default filled in) as YAML text.

    Derived defaults are written as the numbers used: a cart-pole's ``J`` left empty is stored as
    the default rod's inertia (:func:`fricctl.physics.plant.rod_inertia` of m and l), so that the
    file can be run again as it is and says what was simulated.
    """
    d = cfg.model_dump(mode="json")
    if cfg.plant.kind == "cartpole" and d["plant"].get("J") is None:
        d["plant"]["J"] = cfg.plant.J_used
    return yaml.safe_dump(d, sort_keys=False, allow_unicode=True)
