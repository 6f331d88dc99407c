"""ROS 1 bags beside ROS 2 ones: the reader for a bag path and ROS 1 messages as CDR.

`rosbags` reads both formats without a ROS install. A ``.bag`` file is a ROS 1 bag; its
messages are converted to CDR (``typestore.ros1_to_cdr``) so the ROS 2 decoding applies.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from robodiag.errors import DataError

ROS1_SUFFIX = ".bag"
JOINT_STATE = "sensor_msgs/msg/JointState"


def _ros2_joint_state(ros2: Any, msg: Any) -> Any:
    types = ros2.types
    stamp = msg.header.stamp
    header = types["std_msgs/msg/Header"](
        stamp=types["builtin_interfaces/msg/Time"](sec=stamp.sec, nanosec=stamp.nanosec),
        frame_id=msg.header.frame_id)
    return types[JOINT_STATE](header=header, name=list(msg.name), position=msg.position,
                              velocity=msg.velocity, effort=msg.effort)


def bag_reader(path: Path) -> tuple[Any, bool]:
    """(reader class, is ROS 1) for a bag path."""
    if path.is_file() and path.suffix == ROS1_SUFFIX:
        from rosbags.rosbag1 import Reader as Ros1Reader

        return Ros1Reader, True
    from rosbags.rosbag2 import Reader

    return Reader, False


def ros1_errors() -> tuple[type[BaseException], ...]:
    from rosbags.rosbag1 import ReaderError as Ros1ReaderError

    return (Ros1ReaderError,)


def ros1_to_cdr(raws: list[bytes], msgtype: str, bag: str, topic: str) -> list[bytes]:
    """ROS 1 serialised messages as little-endian ROS 2 CDR; DataError naming the first bad one.

    JointState messages become ROS 2 JointState (the ROS 1 header's ``seq`` dropped), so the
    vectorised decoding applies; other types keep their definition.
    """
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    ros2 = get_typestore(Stores.LATEST)
    joint_state = msgtype == JOINT_STATE
    out = []
    for i, raw in enumerate(raws):
        try:
            if joint_state:
                msg = store.deserialize_ros1(raw, msgtype)
                out.append(bytes(ros2.serialize_cdr(_ros2_joint_state(ros2, msg), msgtype)))
            else:
                out.append(bytes(store.ros1_to_cdr(raw, msgtype)))
        except Exception as exc:  # rosbags raises several types on bad bytes
            raise DataError(f"ros1 bag '{bag}' topic {topic} message {i} cannot be decoded as "
                            f"{msgtype} ({type(exc).__name__})") from None
    return out
