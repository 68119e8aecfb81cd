"""Parameter declarations and the check of a run's parameter files, without ROS. Pure.

``Param`` and ``CrossCheck`` declare a node's parameters (``param_node.ParamSet`` turns them into
rclpy declarations and run-time validation). This module also reads ROS 2 parameter files as
rcl does (node-name keys with the ``*`` / ``**`` wildcards, nested namespaces, nested parameter
names joined with '.') so that a launcher can check every value a run would give every node
before it starts one: :func:`check_files` gives one line per problem, each naming the file, the
node, the key and why.

Integers are accepted where a double (or a double array) is declared, as a ROS user writes
them (``K1: [1, 1, 1, 10]``): :func:`coerce` makes them doubles, at start-up and at run time.
"""

import math
import re
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

#: parameters every rclpy node owns, not the node's own declarations
ROS_OWNED = ('use_sim_time', 'start_type_description_service')
ROS_OWNED_PREFIXES = ('qos_overrides.',)


@dataclass
class Param:
    name: str
    default: Any
    description: str
    lo: Optional[float] = None
    hi: Optional[float] = None
    length: Optional[int] = None  # for arrays: required length (None = any >= 1)
    choices: Optional[Sequence[str]] = None
    read_only: bool = False
    validator: Optional[Callable[[Any], Optional[str]]] = None  # returns a reason or None

    @property
    def is_double(self) -> bool:
        """A double or a double array (integers are coerced to it)."""
        d = self.default
        if isinstance(d, (list, tuple)):
            return bool(d) and isinstance(d[0], float)
        return isinstance(d, float)

    def check(self, value) -> Optional[str]:
        """None if the value is acceptable, else the reason."""
        d = self.default
        if isinstance(d, bool):
            if not isinstance(value, bool):
                return f'{self.name} must be a bool, got {value!r}'
        elif isinstance(d, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f'{self.name} must be a number, got {value!r}'
            if not math.isfinite(float(value)):
                return f'{self.name} must be finite, got {value}'
            if isinstance(d, int) and not isinstance(value, int):
                return f'{self.name} must be an integer, got {value!r}'
            r = self._range_reason(float(value))
            if r:
                return r
        elif isinstance(d, str):
            if not isinstance(value, str):
                return f'{self.name} must be a string, got {value!r}'
            if self.choices is not None and value not in self.choices:
                return f'{self.name} must be one of {list(self.choices)}, got "{value}"'
        elif isinstance(d, (list, tuple)):
            if isinstance(value, (str, bytes)):
                return f'{self.name} must be a list, got {value!r}'
            try:
                vals = list(value)
            except TypeError:
                return f'{self.name} must be a list, got {value!r}'
            if self.length is not None and len(vals) != self.length:
                return f'{self.name} needs {self.length} values, got {len(vals)}'
            if len(vals) == 0:
                return f'{self.name} must not be empty'
            if d and isinstance(d[0], str):
                if not all(isinstance(v, str) for v in vals):
                    return f'{self.name} must hold strings, got {vals!r}'
            elif d and isinstance(d[0], bool):
                if not all(isinstance(v, bool) for v in vals):
                    return f'{self.name} must hold bools, got {vals!r}'
            elif d and isinstance(d[0], (int, float)):
                for v in vals:
                    if isinstance(v, bool) or not isinstance(v, (int, float)):
                        return f'{self.name} must hold numbers, got {vals!r}'
                    if isinstance(d[0], int) and not isinstance(v, int):
                        return f'{self.name} must hold integers, got {vals!r}'
                    if not math.isfinite(float(v)):
                        return f'{self.name} must be finite, got {vals}'
                    r = self._range_reason(float(v))
                    if r:
                        return r
        if self.validator is not None:
            return self.validator(value)
        return None

    def _range_reason(self, v: float) -> Optional[str]:
        if self.lo is not None and v < self.lo:
            return f'{self.name}: {v} is below the minimum {self.lo}'
        if self.hi is not None and v > self.hi:
            return f'{self.name}: {v} is above the maximum {self.hi}'
        return None

    def constraints(self) -> str:
        """The range, length and choices in words (the descriptor's additional_constraints)."""
        rng = []
        if self.lo is not None or self.hi is not None:
            rng.append(
                f'[{self.lo if self.lo is not None else "-inf"}, '
                f'{self.hi if self.hi is not None else "inf"}]'
            )
        if self.length is not None:
            rng.append(f'{self.length} values')
        if self.choices is not None:
            rng.append('one of ' + ', '.join(self.choices))
        return '; '.join(rng)


@dataclass
class CrossCheck:
    """A check over several parameters of one ParamSet.

    ``check(values)`` gets the staged full set (name -> value: the current values with the ones
    being set) and returns None if it is consistent, else the reason. It runs when any of
    ``names`` is being set, and once at start-up on the configured values, where a failure
    stops the start (``at_run_time=False``: only then, where a run-time twin of the check knows
    more; ``at_start=False``: not checked at start-up, the node deals with the
    configured values itself)."""

    names: Sequence[str]
    check: Callable[[dict], Optional[str]]
    at_start: bool = True
    at_run_time: bool = True


_NAME_RE = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def node_name_check(v) -> Optional[str]:
    """Validator of a node-name parameter: '' (none), ``name`` (in the node's namespace) or a
    fully qualified ``/ns/name``."""
    if not isinstance(v, str):
        return 'a node name must be a string'
    if v == '':
        return None
    parts = v[1:].split('/') if v.startswith('/') else [v]
    if not all(_NAME_RE.fullmatch(x) for x in parts):
        return f'"{v}" is not a node name (name, or /namespace/name; letters, digits, _)'
    return None


def plain(v):
    """A parameter value as ParamSet stores it (arrays as lists)."""
    if isinstance(v, (list, tuple)) or hasattr(v, 'tolist'):
        return list(v)
    return v


def coerce(spec: Param, value):
    """``value`` with integers made doubles where ``spec`` declares a double (or a double
    array); anything else unchanged (the check then says what is wrong)."""
    if not spec.is_double:
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, (list, tuple)) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    ):
        return [float(v) for v in value]
    return value


def is_ros_owned(name: str) -> bool:
    return name in ROS_OWNED or name.startswith(ROS_OWNED_PREFIXES)


def check_values(
    specs: Sequence[Param], cross_checks: Sequence[CrossCheck], values: Dict[str, Any]
) -> List[Tuple[str, Any, str]]:
    """The start-up check of a node's configured values (name -> value, only those given):
    [(name, value, reason)] of each value that fails its Param (after :func:`coerce`), then of
    each start-up CrossCheck that fails on the defaults with these values."""
    by_name = {s.name: s for s in specs}
    bad = []
    full = {s.name: plain(s.default) for s in specs}
    for name, v in values.items():
        s = by_name.get(name)
        if s is None:
            continue
        v = plain(coerce(s, v))
        reason = s.check(v)
        if reason:
            bad.append((name, v, reason))
        else:
            full[name] = v
    if bad:
        return bad
    for cc in cross_checks:
        if not cc.at_start or not any(n in values for n in cc.names):
            continue
        reason = cc.check(dict(full))
        if reason:
            bad.append((','.join(cc.names), [full[n] for n in cc.names], reason))
    return bad


# --------------------------------------------------------------------------------------------
# ROS 2 parameter files
# --------------------------------------------------------------------------------------------
class ParamsFileError(ValueError):
    """A parameter file that rcl would not load, or that names what no node of the run has:
    ``str()`` is one line naming the file, the key and why."""


def _flatten(prefix: str, d, out: dict):
    for k, v in d.items():
        name = f'{prefix}.{k}' if prefix else str(k)
        if isinstance(v, dict):
            _flatten(name, v, out)
        else:
            out[name] = v


def _rcl_value_reason(value) -> Optional[str]:
    """Why rcl would refuse this YAML value, or None (its types: bool, integer, double,
    string, and lists of one of them)."""
    if value is None:
        return 'has no value'
    if isinstance(value, list):
        if not value:
            return 'an empty list has no type'
        kinds = {type(v) for v in value}
        if any(isinstance(v, (list, dict)) or v is None for v in value):
            return 'a list must hold plain values (no nested lists or mappings)'
        if kinds == {int, float}:
            return None  # rcl refuses it; the launcher writes the doubles it means
        if len(kinds) > 1:
            return f'a list must hold one type, got {sorted(k.__name__ for k in kinds)}'
    elif not isinstance(value, (bool, int, float, str)):
        return f'unsupported value {value!r}'
    return None


_FLOAT_1_2 = (
    r'^(?:[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+'
    r'|[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?)$'
)


def _loader():
    """PyYAML's safe loader reading numbers as rcl does: ``1e6`` and ``1.0e6`` are doubles
    (YAML 1.1, PyYAML's, wants ``1.0e+6`` and reads them as strings)."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_implicit_resolver(
        'tag:yaml.org,2002:float', re.compile(_FLOAT_1_2), list('-+0123456789.')
    )
    return Loader


def read_params_file(path: str) -> List[Tuple[str, Dict[str, Any]]]:
    """[(node-name pattern, {parameter: value})] of a ROS 2 parameter file, in file order
    (nested namespaces joined with '/', a relative name made absolute as rcl does, nested
    parameter names joined with '.'). ParamsFileError names what rcl would refuse."""
    import yaml

    try:
        with open(path) as f:
            doc = yaml.load(f, Loader=_loader())  # noqa: S506 (a SafeLoader)
    except OSError as e:
        raise ParamsFileError(f'{path}: cannot be read ({e.strerror})') from None
    except yaml.YAMLError as e:
        mark = getattr(e, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        what = getattr(e, 'problem', None) or str(e).splitlines()[0]
        raise ParamsFileError(f'{path}: YAML syntax error{where}: {what}') from None
    if doc is None:
        return []
    if not isinstance(doc, dict):
        raise ParamsFileError(f'{path}: the top level must map node names to ros__parameters')
    out = []

    def walk(ns: str, d):
        for k, v in d.items():
            if k == 'ros__parameters':
                if not isinstance(v, dict):
                    raise ParamsFileError(f'{path}: {ns}: ros__parameters must be a mapping')
                params = {}
                _flatten('', v, params)
                for name, value in params.items():
                    reason = _rcl_value_reason(value)
                    if reason:
                        raise ParamsFileError(f'{path}: {ns}: {name}: {reason}')
                out.append((ns if ns.startswith('/') else '/' + ns, params))
            elif isinstance(v, dict):
                walk(f'{ns}/{k}', v)
            else:
                raise ParamsFileError(
                    f'{path}: {ns}/{k}: a key outside ros__parameters '
                    '(parameters go under <node>: ros__parameters:)'
                )

    for k, v in doc.items():
        if not isinstance(v, dict):
            raise ParamsFileError(
                f'{path}: {k}: a node name must map to ros__parameters, got {v!r}'
            )
        if k == 'ros__parameters':
            raise ParamsFileError(f'{path}: ros__parameters needs a node name above it')
        walk(str(k), v)
    return out


def node_pattern(pattern: str) -> 're.Pattern':
    """rcl's node-name wildcards: ``**`` any number of tokens (also none), ``*`` part of one."""
    toks = pattern.strip('/').split('/')
    rx = ''
    for t in toks:
        if t == '**':
            rx += '(/[^/]+)*'
        else:
            rx += '/' + '[^/]*'.join(re.escape(p) for p in t.split('*'))
    return re.compile(rx + '$')


def matches(pattern: str, fqn: str) -> bool:
    return node_pattern(pattern).match(fqn) is not None


def check_files(
    files: Sequence[str],
    nodes: Dict[str, Tuple[Sequence[Param], Sequence[CrossCheck]]],
    user_files: Sequence[str] = (),
) -> List[str]:
    """Every problem of the parameters ``files`` give the run's ``nodes`` (fully qualified
    name -> (specs, cross checks)), one line each naming the file, the node, the key and why:
    a file that does not parse; in ``user_files`` (the operator's own) a node key that matches
    no node of the run; a parameter that no matching node declares; a value that fails its
    declaration or a start-up cross check. Later files win, as with rcl. [] = all good."""
    problems = []
    effective = {fqn: {} for fqn in nodes}  # fqn -> name -> (value, file)
    for path in files:
        try:
            entries = read_params_file(path)
        except ParamsFileError as e:
            problems.append(str(e))
            continue
        for pattern, params in entries:
            hit = [fqn for fqn in nodes if matches(pattern, fqn)]
            if not hit:
                if path in user_files:
                    short = [f.rsplit('/', 1)[-1] for f in nodes]
                    problems.append(
                        f'{path}: {pattern}: names no node of this run (nodes: '
                        f'{", ".join(sorted(nodes))}; e.g. /**/{short[0]})'
                    )
                continue
            for name, value in params.items():
                if is_ros_owned(name):
                    continue
                declared = [fqn for fqn in hit if any(s.name == name for s in nodes[fqn][0])]
                if not declared:
                    problems.append(
                        f'{path}: {pattern}: unknown parameter {name} '
                        f'(not declared by {", ".join(hit)})'
                    )
                    continue
                for fqn in declared:
                    effective[fqn][name] = (value, path)
    for fqn, vals in effective.items():
        specs, cross = nodes[fqn]
        for name, value, reason in check_values(specs, cross, {k: v[0] for k, v in vals.items()}):
            src = (
                vals[name][1] if name in vals else ', '.join(sorted({v[1] for v in vals.values()}))
            )
            problems.append(f'{src}: {fqn}: {name} = {value!r}: {reason}')
    return problems


def normalized(
    entries: Sequence[Tuple[str, Dict[str, Any]]],
    nodes: Dict[str, Tuple[Sequence[Param], Sequence[CrossCheck]]],
) -> dict:
    """A parameter file's entries (:func:`read_params_file`) as the YAML document rcl loads,
    each value coerced to the type the matching node declares (so a list of integers and
    doubles, which rcl refuses, is the list of doubles it means)."""
    doc = {}
    for pattern, params in entries:
        hit = [fqn for fqn in nodes if matches(pattern, fqn)]
        out = doc.setdefault(pattern, {'ros__parameters': {}})['ros__parameters']
        for name, value in params.items():
            spec = next((s for fqn in hit for s in nodes[fqn][0] if s.name == name), None)
            out[name] = coerce(spec, value) if spec is not None else value
    return doc
