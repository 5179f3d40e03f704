"""
The ``/tf`` of a bag, odom -> base_link, derived from the odometry (pure rosbags).

Foxglove's 3D panel needs a transform path from ``base_link`` to the display frame
``odom``.  No Python tf2_msgs package exists for the PyPI ROS wheels, so bag writers
(the recorder and the offline writer) write one tf2_msgs/TFMessage per odometry
message, with its stamp, frames, position and orientation, through rosbags' Jazzy
typestore.
"""

from typing import Any

from herald_sim.ros.interface import TF_TYPE
from rosbags.typesys import get_typestore, Stores

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ODOMETRY_TYPE = 'nav_msgs/msg/Odometry'


def tf_from_odometry(odometry_cdr: bytes) -> bytes:
    """Return the CDR of the TFMessage with the one transform of an Odometry (CDR)."""
    types = TYPESTORE.types
    odom: Any = TYPESTORE.deserialize_cdr(odometry_cdr, ODOMETRY_TYPE)
    position = odom.pose.pose.position
    transform = types['geometry_msgs/msg/TransformStamped'](
        header=odom.header, child_frame_id=odom.child_frame_id,
        transform=types['geometry_msgs/msg/Transform'](
            translation=types['geometry_msgs/msg/Vector3'](
                x=position.x, y=position.y, z=position.z),
            rotation=odom.pose.pose.orientation))
    return bytes(TYPESTORE.serialize_cdr(types[TF_TYPE](transforms=[transform]), TF_TYPE))
