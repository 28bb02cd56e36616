"""Typed YAML loading with one clear error naming the offending key.

Drake's `yaml_load_typed` does the loading; before it, `check_yaml_against_schema` walks the
YAML node tree along the schema and reports unknown keys, wrong scalar types and unknown
`!Tag`s with the full key path (`terrain.step_height: expected a number, got 'abc'`).
It also lets an untagged mapping refine a tagged default (`terrain: {step_depth: 0.25}`
over a `!Stairs` scenario), which Drake's Python loader would otherwise read as the first
variant of the union.
"""

import dataclasses
import io
import re
import types
import typing

import yaml
from pydrake.common.yaml import yaml_load_typed


class ConfigError(ValueError):
    """Bad configuration input; the message names the key."""


def _fields(schema) -> dict:
    """{field name: type} for a dataclass or a Drake bound config struct."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {field.name: hints[field.name] for field in dataclasses.fields(schema)}
    if hasattr(schema, "__fields__"):
        return {field.name: field.type for field in schema.__fields__}
    return {}


def _is_union(annotation) -> bool:
    return typing.get_origin(annotation) in (typing.Union, types.UnionType)


def _describe(node) -> str:
    if isinstance(node, yaml.ScalarNode):
        return repr(node.value)
    return "a mapping" if isinstance(node, yaml.MappingNode) else "a list"


class YamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads YAML 1.2's exponent floats without a dot
    (1e9, 2E-3) as numbers; YAML 1.1, PyYAML's, reads them as strings."""


_EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$")
"""A float with an exponent, with or without a dot (YAML 1.2)."""

_YAML11_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+][0-9]+)?$")
"""The same as YAML 1.1 (PyYAML's SafeLoader) reads it: a dot, and a signed exponent."""

YamlLoader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789."))


def _spell_floats(node):
    """Rewrites every float scalar YAML 1.1 would not read as one (1e9) as one it does
    (1.0000000000000000e+09), for the serializer and Drake's loader downstream."""
    if isinstance(node, yaml.ScalarNode):
        value = node.value
        if (
            node.tag == "tag:yaml.org,2002:float"
            and node.style is None
            and _EXPONENT_FLOAT.match(value)
            and not _YAML11_FLOAT.match(value)
        ):
            node.value = f"{float(value):.16e}"
        return
    if isinstance(node, yaml.SequenceNode):
        for child in node.value:
            _spell_floats(child)
    elif isinstance(node, yaml.MappingNode):
        for _, value in node.value:
            _spell_floats(value)


def _expand_merge_keys(node):
    """Expands YAML merge keys (`<<: *anchor`) in place, as PyYAML's constructor does (a key
    beside the merge wins), so the checker sees the keys the loader will read."""
    if isinstance(node, yaml.SequenceNode):
        for child in node.value:
            _expand_merge_keys(child)
    elif isinstance(node, yaml.MappingNode):
        YamlLoader("").flatten_mapping(node)
        merged = {}
        for key_node, value_node in node.value:
            merged[key_node.value] = (key_node, value_node)
        node.value = list(merged.values())
        for _, value_node in node.value:
            _expand_merge_keys(value_node)


_SCALAR_KINDS = {
    "tag:yaml.org,2002:int": "int",
    "tag:yaml.org,2002:float": "float",
    "tag:yaml.org,2002:bool": "bool",
    "tag:yaml.org,2002:str": "str",
    "tag:yaml.org,2002:null": "null",
}


def _check(node, annotation, default, path: str):
    key = path or "<top level>"
    origin = typing.get_origin(annotation)
    if _is_union(annotation):
        options = [option for option in typing.get_args(annotation) if option is not type(None)]
        if isinstance(node, yaml.ScalarNode) and node.value in ("null", "~", ""):
            if type(None) in typing.get_args(annotation):
                return
        if isinstance(node, yaml.MappingNode) and len(options) > 1:
            if not node.tag.startswith("!") or node.tag.startswith("!!"):
                if default is None or type(default) not in options:
                    names = ", ".join(f"!{option.__name__}" for option in options)
                    raise ConfigError(f"{key}: needs a type tag, one of {names}")
                node.tag = f"!{type(default).__name__}"
            chosen = next((option for option in options if option.__name__ == node.tag[1:]), None)
            if chosen is None:
                names = ", ".join(f"!{option.__name__}" for option in options)
                raise ConfigError(f"{key}: unknown type {node.tag} (choose one of {names})")
            same = default is not None and type(default) is chosen
            _check_mapping(node, chosen, default if same else None, path)
            return
        if len(options) == 1:
            _check(node, options[0], default, path)
        return
    if origin in (list, list):
        if not isinstance(node, yaml.SequenceNode):
            raise ConfigError(f"{key}: expected a list, got {_describe(node)}")
        (item_type,) = typing.get_args(annotation) or (typing.Any,)
        for index, item in enumerate(node.value):
            _check(item, item_type, None, f"{path}[{index}]")
        return
    if origin in (dict, dict):
        if not isinstance(node, yaml.MappingNode):
            raise ConfigError(f"{key}: expected a mapping, got {_describe(node)}")
        return
    if annotation in (float, int, bool, str):
        if not isinstance(node, yaml.ScalarNode):
            raise ConfigError(f"{key}: expected a {annotation.__name__}, got {_describe(node)}")
        kind = _SCALAR_KINDS.get(node.tag, "other")  # compose resolved the implicit tag
        ok = {
            float: kind in ("int", "float"),
            int: kind == "int",
            bool: kind == "bool",
            str: kind == "str",
        }[annotation]
        if not ok:
            wanted = {
                float: "a number",
                int: "a whole number",
                bool: "true or false",
                str: "a string",
            }[annotation]
            raise ConfigError(f"{key}: expected {wanted}, got {_describe(node)}")
        return
    if _fields(annotation):
        _check_mapping(node, annotation, default, path)


def _check_mapping(node, schema, default, path: str):
    key = path or "<top level>"
    if not isinstance(node, yaml.MappingNode):
        raise ConfigError(f"{key}: expected a mapping, got {_describe(node)}")
    fields = _fields(schema)
    for key_node, value_node in node.value:
        name = key_node.value
        child_path = f"{path}.{name}" if path else name
        if name not in fields:
            known = ", ".join(sorted(fields)) or "none"
            raise ConfigError(f"{child_path}: unknown key (known keys here: {known})")
        child_default = getattr(default, name, None) if default is not None else None
        _check(value_node, fields[name], child_default, child_path)


def load_typed(*, schema, data: str, defaults=None, path: str = ""):
    """yaml_load_typed(schema, data, defaults) with key-naming errors (ConfigError)."""
    try:
        root = yaml.compose(io.StringIO(data), Loader=YamlLoader)
    except yaml.YAMLError as error:
        raise ConfigError(f"{path or 'yaml'}: not valid YAML ({error.problem})") from None
    if root is None:
        return defaults if defaults is not None else schema()
    _expand_merge_keys(root)
    _spell_floats(root)
    _check_mapping(root, schema, defaults, path)
    text = yaml.serialize(root, Dumper=yaml.SafeDumper)
    try:
        return yaml_load_typed(schema=schema, data=text, defaults=defaults)
    except Exception as error:  # noqa: BLE001  (a residual case the checker missed)
        raise ConfigError(f"{path or 'yaml'}: {error}") from None


def _tag_unions(node, value):
    """Sets the !Tag of every union-typed field in the node tree (Drake's dumper omits the
    tag of a union's first type, which the loader then could not tell apart)."""
    if not isinstance(node, yaml.MappingNode):
        return
    fields = _fields(type(value))
    for key_node, value_node in node.value:
        name = key_node.value
        if name not in fields:
            continue
        child = getattr(value, name)
        if _is_union(fields[name]) and dataclasses.is_dataclass(child):
            value_node.tag = f"!{type(child).__name__}"
        if _fields(type(child)):
            _tag_unions(value_node, child)


def dump_typed(value) -> str:
    """yaml_dump_typed(value) with every union member tagged, so load_typed re-reads it."""
    from pydrake.common.yaml import yaml_dump_typed

    root = yaml.compose(yaml_dump_typed(value), Loader=yaml.SafeLoader)
    _tag_unions(root, value)
    return yaml.serialize(root, Dumper=yaml.SafeDumper)
