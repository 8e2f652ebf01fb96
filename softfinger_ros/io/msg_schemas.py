# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The message types the bag tools read and write, and their ros2msg definitions.

A bag embeds each type's *complete* definition the way rosbag2 (Jazzy) does: the type's .msg
text, then for every dependency not yet included, in sorted order and depth first, a line of 80
``=``, a line ``MSG: pkg/Type`` (the name as written in the field) and that .msg text, each
dependency block preceded by a newline. The results live in ``msg_schemas/`` (one file per type,
``pkg__msg__Type.msg``); ``python -m softfinger_ros.io.msg_schemas SHARE_DIR`` regenerates them
from installed interface files, and a test checks them against the ones installed with the ROS
wheels.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path
import re
import sys


JOINT_STATE = 'sensor_msgs/msg/JointState'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
FLOAT64 = 'std_msgs/msg/Float64'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
CLOCK = 'rosgraph_msgs/msg/Clock'
MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
GRASP_STATE = 'softfinger_msgs/msg/GraspState'
KNOWN_TYPES = (JOINT_STATE, POSE_STAMPED, FLOAT64, DIAGNOSTIC_ARRAY, CLOCK, MARKER_ARRAY,
               WRENCH_STAMPED, GRASP_STATE)

# RIHS01 type description hashes (REP-2011) of the Jazzy interfaces, written as rosbag2 writes
# `topic_type_hash`; checked against the wheels' <pkg>/msg/<Type>.json by the tests.
TYPE_HASHES = {
    JOINT_STATE: 'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e',
    POSE_STAMPED: 'RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8',
    FLOAT64: 'RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a',
    DIAGNOSTIC_ARRAY: 'RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e',
    CLOCK: 'RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564',
    MARKER_ARRAY: 'RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf',
    WRENCH_STAMPED: 'RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77',
    GRASP_STATE: 'RIHS01_88f8f9645e66b3afb28650867de54cffdb5ac4a13326617b400b54ba76375087',
}

SEPARATOR = '=' * 80
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string'}


def schema_file_name(type_name: str) -> str:
    """``sensor_msgs/msg/JointState`` -> ``sensor_msgs__msg__JointState.msg``."""
    return type_name.replace('/', '__') + '.msg'


def _dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name not in _PRIMITIVES:
            found.add(name if '/' in name else f'{package}/{name}')
    return sorted(found)


def complete_definition(type_name: str, share_dir: Path | None = None) -> str:
    """
    Return the complete ros2msg definition of ``type_name``.

    It is built from the .msg files of ``share_dir/<pkg>/msg/``, or of each package's installed
    share directory (ament index).
    """
    seen: set[str] = set()

    def text_of(name: str) -> str:
        package, _, msg = name.replace('/msg/', '/').partition('/')
        share = Path(share_dir) / package if share_dir is not None else _package_share(package)
        text = (share / 'msg' / f'{msg}.msg').read_text()
        for dep in _dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                text += f'\n{SEPARATOR}\nMSG: {dep}\n' + text_of(dep)
        return text

    return text_of(type_name)


def _package_share(package: str) -> Path:
    """Return a package's share directory: from the ament index, else this environment's share/."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(package))
    except (ImportError, OSError, LookupError):
        share = Path(sys.prefix) / 'share' / package
        if (share / 'msg').is_dir():
            return share
        raise LookupError(f'package {package!r} is not installed') from None


def installed_schema(type_name: str) -> tuple[str, str]:
    """
    Return (complete definition, RIHS01 type hash or "") of any installed message type.

    Both as rosbag2 builds them; OSError/LookupError if the type is not installed.
    """
    package, _, name = type_name.split('/')
    text = complete_definition(type_name)
    description = _package_share(package) / 'msg' / f'{name}.json'
    type_hash = ''
    if description.is_file():
        import json
        hashes = json.loads(description.read_text()).get('type_hashes', [])
        type_hash = next((h['hash_string'] for h in hashes if h['type_name'] == type_name), '')
    return text, type_hash


def schema_dir() -> Path:
    """
    Return the ``msg_schemas/`` directory of the source tree, else the installed one.

    The installed one is ``share/softfinger_ros/msg_schemas``.
    """
    source = Path(__file__).resolve().parents[2] / 'msg_schemas'
    if source.is_dir():
        return source
    installed = Path(sys.prefix) / 'share' / 'softfinger_ros' / 'msg_schemas'
    if installed.is_dir():
        return installed
    from ament_index_python.packages import get_package_share_directory  # only on a ROS install
    return Path(get_package_share_directory('softfinger_ros')) / 'msg_schemas'


@lru_cache(maxsize=None)
def definition(type_name: str) -> str:
    """Return the bundled complete definition of one of :data:`KNOWN_TYPES`."""
    if type_name not in KNOWN_TYPES:
        raise KeyError(f"no bundled schema for {type_name!r}; known: {', '.join(KNOWN_TYPES)}")
    return (schema_dir() / schema_file_name(type_name)).read_text()


def main(argv: list[str] | None = None) -> None:
    """Regenerate ``msg_schemas/`` from a ROS share directory (e.g. .venv/share)."""
    args = sys.argv[1:] if argv is None else argv
    share = Path(args[0]) if args else Path(sys.prefix) / 'share'
    out = Path(__file__).resolve().parents[2] / 'msg_schemas'
    for type_name in KNOWN_TYPES:
        (out / schema_file_name(type_name)).write_text(complete_definition(type_name, share))
        print(out / schema_file_name(type_name))


if __name__ == '__main__':
    main()
