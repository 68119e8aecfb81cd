"""The rclpy glue of the parameter framework: declared, ranged, validated parameters.

Usage in a node::

    SPECS = [
        Param('rate_hz', 100.0, 'output rate', lo=1.0, hi=1000.0),
        Param('gains', [1.0, 2.0], 'diagonal gains', length=2, lo=0.0),
        Param('mode', 'field', 'noise profile', choices=('none', 'field')),
        Param('depth_min', 0.0, 'shallowest depth (m)', lo=0.0),
        Param('depth_max', 100.0, 'deepest depth (m)', lo=0.0),
    ]
    CHECKS = [CrossCheck(('depth_min', 'depth_max'), lambda v: None if v['depth_min'] <
                         v['depth_max'] else 'depth_min must be below depth_max')]
    self.params = ParamSet(self, SPECS, on_change=self._apply, cross_checks=CHECKS)

``ParamSet`` declares every parameter with a ParameterDescriptor (description, range for
scalars, read_only where asked) and validates every set at run time (``set_parameters``,
``set_parameters_atomically``, and the ``<node>/set_parameters*`` services, i.e.
``ros2 param set``) in two phases:

1. *Validate* (rclpy's on-set callback): each value against its ``Param`` (type, length, range,
   choices, ``validator``), then every ``CrossCheck`` that names a parameter being set, on the
   staged full set (the current values with the new ones). Nothing changes in this phase: a
   rejection (also one of rclpy's own checks: read-only, type, range, an undeclared name) is
   logged as a warning with its reason and returned in the SetParametersResult, and all the
   old values stay, with their effects.
2. *Apply* (rclpy's post-set callback, only after the whole set succeeded): the values are
   stored, then ``on_change(name, value)`` runs for each of them, with every new value of the
   set already readable through ``params[name]``. ``on_change`` must not fail: anything that
   can fail belongs in a ``validator`` or a ``CrossCheck``.

At start-up a configured value that fails its check, or a failing start-up ``CrossCheck``,
raises :class:`ParamConfigError` (one line: node, parameter, value, reason): a node never runs
on a value that was asked for and refused, nor on a default in its place. ``spin_node`` prints
that line and exits 2. Integers where a double is declared are taken as doubles, at start-up
and at run time (``params.coerce``). The declarations themselves (``Param``, ``CrossCheck``)
and the check of a whole run's parameter files live in the pure ``rov_msgs_py.params``.
"""

import math
from typing import Any, Callable, Optional, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterNotDeclaredException,
)
from rclpy.parameter import Parameter

from rov_msgs_py.params import CrossCheck, Param, coerce, plain  # noqa: F401 (re-exported)


def descriptor(spec: Param) -> ParameterDescriptor:
    """The rclpy ParameterDescriptor of a Param: description, read_only, the range in words
    (additional_constraints) and, for a scalar with both bounds, the numeric range."""
    desc = ParameterDescriptor(
        name=spec.name, description=spec.description, read_only=spec.read_only
    )
    desc.additional_constraints = spec.constraints()
    d = spec.default
    if isinstance(d, float) and spec.lo is not None and spec.hi is not None:
        desc.floating_point_range = [
            FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi), step=0.0)
        ]
    elif (
        isinstance(d, int)
        and not isinstance(d, bool)
        and spec.lo is not None
        and spec.hi is not None
    ):
        desc.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return desc


class ParamConfigError(ValueError):
    """A configured value (parameter file, ``-p``, overrides) that fails its declaration or a
    start-up cross check: the node does not start. ``str()`` is one line naming the node, the
    parameter, the value and why."""

    def __init__(self, node: str, name: str, value, reason: str):
        self.node, self.name, self.value, self.reason = node, name, value, reason
        super().__init__(f'{node}: parameter {name} = {value!r}: {reason}')


def one_line(e: Exception) -> str:
    """An exception's text on one line (rclpy's messages span several)."""
    return ' '.join(str(e).split())


class ParamSet:
    """Declares, validates and exposes a node's parameters (see module docstring).

    ``on_change(name, value)`` applies a value after the set succeeded (must not fail);
    ``cross_checks``: CrossCheck list, validated with the per-parameter checks."""

    def __init__(
        self,
        node,
        specs: Sequence[Param],
        on_change: Optional[Callable[[str, Any], None]] = None,
        cross_checks: Sequence[CrossCheck] = (),
    ):
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._on_change = on_change
        self._cross = list(cross_checks)
        for cc in self._cross:
            unknown = [n for n in cc.names if n not in self._specs]
            if unknown:
                raise ValueError(f'CrossCheck names undeclared parameters {unknown}')
        self._values = {}
        defaults = {}
        fqn = node.get_fully_qualified_name()
        overrides = getattr(node, '_parameter_overrides', {})
        for s in specs:
            default = list(s.default) if isinstance(s.default, tuple) else s.default
            defaults[s.name] = default
            if s.name in overrides:  # integers where doubles are declared: the doubles
                v0 = plain(overrides[s.name].value)
                v1 = coerce(s, v0)
                reason = s.check(v1)  # before rclpy's declaration: the reason in our words
                if reason:
                    raise ParamConfigError(fqn, s.name, v1, reason)
                if v1 is not v0:
                    overrides[s.name] = Parameter(s.name, value=v1)
            try:
                p = node.declare_parameter(s.name, default, descriptor(s))
            except (InvalidParameterValueException, InvalidParameterTypeException) as e:
                v = overrides[s.name].value if s.name in overrides else default
                raise ParamConfigError(fqn, s.name, plain(v), one_line(e)) from None
            v = plain(p.value)
            reason = s.check(v)
            if reason:
                raise ParamConfigError(fqn, s.name, v, reason)
            self._values[s.name] = v
        for cc in self._cross:
            if not cc.at_start:
                continue
            if cc.check(dict(defaults)) is not None:
                raise ValueError(f'the defaults of {list(cc.names)} fail their own check')
            reason = cc.check(dict(self._values))
            if reason:
                raise ParamConfigError(
                    fqn, ','.join(cc.names), [self._values[n] for n in cc.names], reason
                )
        node.add_pre_set_parameters_callback(self._log_descriptor_rejection)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def __getitem__(self, name):
        return self._values[name]

    @property
    def specs(self) -> tuple:
        """The Param specs, in declaration order."""
        return tuple(self._specs.values())

    def _reject(self, reason: str) -> SetParametersResult:
        self._node.get_logger().warn(f'rejected parameter: {reason}')
        return SetParametersResult(successful=False, reason=reason)

    def _log_descriptor_rejection(self, params):
        """Pre-set callback. rclpy checks each value against its descriptor (read-only, type,
        range) and refuses an undeclared name before the on-set callback runs, and returns
        that rejection without any log line: log it here (with rclpy's reason). Integers set
        where doubles are declared (``ros2 param set K1 "[1, 1, 1, 10]"``) pass on as doubles;
        the list passes otherwise unchanged."""
        node = self._node
        params = [self._coerced(p) for p in params]
        for p in params:
            if not node.has_parameter(p.name):
                if getattr(node, '_allow_undeclared_parameters', False):
                    continue
                self._reject(str(ParameterNotDeclaredException(p.name)))
                break  # rclpy raises at the first undeclared name
            d = node.describe_parameter(p.name)
            reason = None
            if d.read_only:
                reason = f'Trying to set a read-only parameter: {p.name}.'
            elif not d.dynamic_typing and p.type_ == Parameter.Type.NOT_SET:
                reason = 'Static parameter cannot be undeclared'
            elif not d.dynamic_typing and p.type_.value != d.type:
                reason = (
                    f"Wrong parameter type, expected '{Parameter.Type(d.type)}' got '{p.type_}'"
                )
            else:
                rng = None
                if p.type_ == Parameter.Type.DOUBLE and d.floating_point_range:
                    rng = d.floating_point_range[0]
                elif p.type_ == Parameter.Type.INTEGER and d.integer_range:
                    rng = d.integer_range[0]
                if rng is not None:
                    lo = min(rng.from_value, rng.to_value)
                    hi = max(rng.from_value, rng.to_value)
                    v = p.value
                    edge = math.isclose(v, lo, rel_tol=node.PARAM_REL_TOL) or math.isclose(
                        v, hi, rel_tol=node.PARAM_REL_TOL
                    )
                    if not edge and not lo < v < hi:
                        reason = f'Parameter {p.name} out of range Min: {lo}, Max: {hi}, value: {v}'
            if reason:
                self._reject(reason)
                break  # rclpy stops at the first rejection as well
        return list(params)

    def _coerced(self, p: Parameter) -> Parameter:
        spec = self._specs.get(p.name)
        if spec is None or p.type_ not in (Parameter.Type.INTEGER, Parameter.Type.INTEGER_ARRAY):
            return p
        v = coerce(spec, plain(p.value))
        return p if v is p.value else Parameter(p.name, value=v)

    def _validate(self, params) -> SetParametersResult:
        """On-set callback: per-parameter checks, then the cross checks on the staged full set.
        Changes nothing (see the module docstring)."""
        staged = dict(self._values)
        changed = set()
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue  # use_sim_time and other ROS-owned parameters
            v = plain(p.value)
            reason = f'{p.name} is read-only at run time' if spec.read_only else spec.check(v)
            if reason:
                return self._reject(reason)
            staged[p.name] = v
            changed.add(p.name)
        for cc in self._cross:
            if cc.at_run_time and changed.intersection(cc.names):
                reason = cc.check(dict(staged))
                if reason:
                    return self._reject(reason)
        return SetParametersResult(successful=True)

    def _apply(self, params):
        """Post-set callback (the whole set succeeded): store every value, then on_change."""
        changed = []
        for p in params:
            if p.name in self._specs:
                self._values[p.name] = plain(p.value)
                changed.append(p.name)
        if self._on_change is None:
            return
        for name in changed:
            try:
                self._on_change(name, self._values[name])
            except Exception as e:  # noqa: BLE001  (a validation gap: the value is stored)
                self._node.get_logger().error(
                    f'parameter {name}: applying {self._values[name]} failed after it was '
                    f'accepted ({type(e).__name__}: {e}); validate it in a check instead'
                )

    def set_quietly(self, name: str, value):
        """Set a parameter from inside the node (e.g. the latched setpoint) through ROS."""
        self._node.set_parameters([Parameter(name, value=value)])
