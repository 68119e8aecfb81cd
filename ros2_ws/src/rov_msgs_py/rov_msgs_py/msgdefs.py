"""ROS 2 message definition text (the ``ros2msg`` schema encoding), as rosbag2 writes it. Pure.

A schema of encoding ``ros2msg`` (MCAP, the Foxglove WebSocket protocol) is the ``.msg`` file of
the type followed by every message type it depends on, depth first, each level in sorted order
(rosbag2 keeps them in a std::set), each once, each behind a separator line of 80 ``=`` and
``MSG: pkg/Type`` (rosbag2's ``LocalMessageDefinitionSource``). The one builder of the suite:
the MCAP recorder (rov_bringup.mcap_record) and the Foxglove bridge both use it.

    <text of nav_msgs/msg/Odometry.msg>
    ================================================================================
    MSG: std_msgs/Header
    <text of std_msgs/msg/Header.msg>
    ================================================================================
    MSG: builtin_interfaces/Time
    ...

The ``.msg`` files are looked up under ``<prefix>/share/<pkg>/msg/`` for every prefix of
``AMENT_PREFIX_PATH`` and the Python environment's own prefix (where the ROS 2 wheels put them).
Nothing here imports rclpy; any caller (the Foxglove bridge, an MCAP writer) can share it.
"""

import os
import re
import sys
from functools import lru_cache
from typing import Iterable, List, Optional, Tuple

SEPARATOR = '=' * 80

#: the primitive field types of the ROS 2 IDL (no dependency)
PRIMITIVES = frozenset(
    'bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 '
    'string wstring'.split()
)


class MsgDefError(LookupError):
    """A message type whose .msg file cannot be found (or a malformed type name)."""


def split_type(type_name: str) -> Tuple[str, str]:
    """'nav_msgs/msg/Odometry' or 'nav_msgs/Odometry' -> ('nav_msgs', 'Odometry')."""
    parts = type_name.strip().split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise MsgDefError(f'not a message type name: {type_name!r}')


def search_prefixes(extra: Iterable[str] = ()) -> List[str]:
    """The install prefixes searched for share/<pkg>/msg/: ``extra``, AMENT_PREFIX_PATH, the
    interpreter's prefix (the wheels' share/)."""
    out = list(extra)
    out += [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    out += [sys.prefix]
    seen, uniq = set(), []
    for p in out:
        if p not in seen:
            seen.add(p)
            uniq.append(p)
    return uniq


def dependencies(text: str, package: str) -> List[str]:
    """The non-primitive field types of a .msg text, in order of appearance, each once, as
    'pkg/Type' (a bare type is of the same package; ``Header`` is std_msgs/Header)."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tok = line.split()[0]
        base = re.sub(r'\[.*\]$', '', tok)  # arrays: T[], T[N], T[<=N]
        base = re.sub(r'<=\d+$', '', base)  # bounded strings
        if base in PRIMITIVES:
            continue
        if base == 'Header':
            dep = 'std_msgs/Header'
        elif '/' in base:
            dep = '/'.join(split_type(base))
        else:
            dep = f'{package}/{base}'
        if dep not in out:
            out.append(dep)
    return out


def find_msg_file(type_name: str, prefixes: Optional[Iterable[str]] = None) -> str:
    pkg, name = split_type(type_name)
    for p in prefixes if prefixes is not None else search_prefixes():
        f = os.path.join(p, 'share', pkg, 'msg', f'{name}.msg')
        if os.path.isfile(f):
            return f
    raise MsgDefError(f'no {pkg}/msg/{name}.msg under share/ of {list(prefixes or [])}')


def _read(type_name: str, prefixes) -> str:
    with open(find_msg_file(type_name, prefixes), encoding='utf-8') as f:
        return f.read()


def message_definition(type_name: str, prefixes: Optional[Iterable[str]] = None) -> str:
    """The full ros2msg definition of ``type_name`` ('pkg/msg/Type' or 'pkg/Type'), rosbag2
    style (module docstring). Raises MsgDefError when a file is missing."""
    prefixes = tuple(prefixes) if prefixes is not None else tuple(search_prefixes())
    return _definition(type_name, prefixes)


@lru_cache(maxsize=256)
def _definition(type_name: str, prefixes: Tuple[str, ...]) -> str:
    root = '/'.join(split_type(type_name))
    seen = {root}

    def walk(t: str, depth: int) -> str:
        if depth > 50:
            raise MsgDefError(f'message definition of {root} nests deeper than 50 levels')
        text = _read(t, prefixes)
        out = text
        for dep in sorted(dependencies(text, split_type(t)[0])):  # rosbag2's std::set order
            if dep not in seen:
                seen.add(dep)
                out += f'\n{SEPARATOR}\nMSG: {dep}\n' + walk(dep, depth + 1)
        return out

    return walk(root, 0)


def schema_name(type_name: str) -> str:
    """The schema name of a channel of that type: 'pkg/msg/Type' (rosbag2 / Foxglove)."""
    pkg, name = split_type(type_name)
    return f'{pkg}/msg/{name}'
