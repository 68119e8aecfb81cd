"""The gamepad mapping of the controller's ``joy`` input (pure): a sensor_msgs/Joy's axes and
buttons -> the stick [surge, sway, heave, yaw] in [-1, 1] and the actions of pressed buttons.

The mapping is one YAML file (config/joy.yaml, the ``joy_file`` parameter): per stick axis a Joy
axis index and a scale, a deadman button (held while flying; released, the stick is zero) and
action -> button. An action fires on the press (the rising edge), not while the button is held,
and the first message only records the buttons (a button held at start-up fires nothing).
"""

import math
from dataclasses import dataclass, field
from typing import Dict, List, Tuple

import numpy as np
import yaml

from rov_msgs_py.paths import packaged_config

DEFAULT_JOY_FILE = packaged_config('joy.yaml')
STICK_AXES = ('surge', 'sway', 'heave', 'yaw')
#: what a button can do: a mode, dp/hold, or toggle a hold of the pilot modes
ACTIONS = ('off', 'manual', 'assisted', 'station', 'hold', 'depth_hold', 'heading_hold')
#: an axis beyond this is not a joystick's (the joy driver gives [-1, 1])
AXIS_LIMIT = 1.0 + 1e-6


class JoyError(ValueError):
    """A Joy message the mapping cannot use (the text says why)."""


@dataclass(frozen=True)
class JoyMapping:
    """axes: per STICK_AXES (Joy axis index or -1, scale); deadman: button index or -1;
    buttons: action -> button index."""

    axes: Tuple[Tuple[int, float], ...] = ((1, 1.0), (0, -1.0), (3, -1.0), (2, -1.0))
    deadman: int = -1
    buttons: Dict[str, int] = field(default_factory=dict)

    def __post_init__(self):
        if len(self.axes) != len(STICK_AXES):
            raise ValueError(f'joy mapping needs the axes {list(STICK_AXES)}')
        for name, (i, k) in zip(STICK_AXES, self.axes):
            if not isinstance(i, int) or i < -1:
                raise ValueError(f'joy axis {name}: index must be an integer >= -1, got {i!r}')
            if not math.isfinite(k) or abs(k) > 10.0:
                raise ValueError(f'joy axis {name}: scale must be finite within +-10, got {k!r}')
        for name, b in list(self.buttons.items()) + [('deadman', self.deadman)]:
            if name != 'deadman' and name not in ACTIONS:
                raise ValueError(f'joy button action {name!r} is not one of {list(ACTIONS)}')
            if (
                not isinstance(b, int)
                or isinstance(b, bool)
                or b < (-1 if name == 'deadman' else 0)
            ):
                raise ValueError(f'joy button {name}: index must be an integer, got {b!r}')

    @property
    def min_axes(self) -> int:
        return max(i for i, _k in self.axes) + 1

    @property
    def min_buttons(self) -> int:
        return max([self.deadman] + list(self.buttons.values())) + 1


def load_joy_mapping(path: str = '') -> JoyMapping:
    """The mapping file (default: the packaged config/joy.yaml). Raises ValueError naming the
    file and what is wrong."""
    path = path or DEFAULT_JOY_FILE
    try:
        with open(path, encoding='utf-8') as f:
            d = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as e:
        raise ValueError(f'{path}: cannot be read ({e})') from None
    try:
        if not isinstance(d, dict) or set(d) - {'axes', 'deadman', 'buttons'}:
            raise ValueError('the keys are axes, deadman and buttons')
        ax = d.get('axes') or {}
        if not isinstance(ax, dict) or set(ax) - set(STICK_AXES):
            raise ValueError(f'axes must map {list(STICK_AXES)} to {{index, scale}}')
        axes = []
        for name in STICK_AXES:
            a = ax.get(name) or {'index': -1}
            if not isinstance(a, dict) or set(a) - {'index', 'scale'}:
                raise ValueError(f'axis {name} must be {{index, scale}}')
            axes.append((a.get('index', -1), float(a.get('scale', 1.0))))
        buttons = d.get('buttons') or {}
        if not isinstance(buttons, dict):
            raise ValueError('buttons must map actions to button indices')
        if any(isinstance(k, bool) for k in buttons):
            raise ValueError('a button action read as true / false: quote "off" (YAML 1.1)')
        return JoyMapping(tuple(axes), d.get('deadman', -1), dict(buttons))
    except (TypeError, ValueError) as e:
        raise ValueError(f'{path}: {e}') from None


class JoyMapper:
    """The mapping applied to a stream of Joy messages (it keeps the last buttons)."""

    def __init__(self, mapping: JoyMapping):
        self.mapping = mapping
        self._buttons = None  # the last message's, for the rising edges

    def update(self, axes, buttons) -> Tuple[np.ndarray, List[str]]:
        """A Joy's axes and buttons -> (stick [surge, sway, heave, yaw] in [-1, 1], the
        actions of the buttons pressed since the last message, in ACTIONS order). JoyError
        if the message is too short for the mapping or holds a value no joystick gives (the
        buttons of a rejected message are not recorded)."""
        m = self.mapping
        a = np.asarray(axes, dtype=float).reshape(-1)
        if a.size < m.min_axes or len(buttons) < m.min_buttons:
            raise JoyError(
                f'joy has {a.size} axes and {len(buttons)} buttons, the mapping needs '
                f'{m.min_axes} and {m.min_buttons}'
            )
        if not np.all(np.isfinite(a)) or np.any(np.abs(a) > AXIS_LIMIT):
            raise JoyError(f'joy axes must be finite within [-1, 1], got {a.tolist()}')
        b = [int(x) for x in buttons]
        if any(x not in (0, 1) for x in b):
            raise JoyError(f'joy buttons must be 0 or 1, got {b}')
        stick = np.zeros(4)
        if m.deadman < 0 or b[m.deadman]:
            for k, (i, scale) in enumerate(m.axes):
                if i >= 0:
                    stick[k] = scale * a[i]
        stick = np.clip(stick, -1.0, 1.0)
        prev, self._buttons = self._buttons, b
        if prev is None:
            return stick, []
        pressed = [
            act
            for act in ACTIONS
            if act in m.buttons
            and b[m.buttons[act]]
            and not (m.buttons[act] < len(prev) and prev[m.buttons[act]])
        ]
        return stick, pressed
