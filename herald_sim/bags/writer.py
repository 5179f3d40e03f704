"""
The one bag writer set-up: a rosbag2 bag (metadata.yaml v9 + MCAP) with one connection per topic.

``BagWriter`` wraps rosbags' ``Writer`` with the Jazzy typestore, counts the messages
written per topic, writes ``/tf`` beside each odometry message when asked, and stores
the run's custom_data; the recorder (live) and the offline writer both use it.
"""

import json
from pathlib import Path
from types import TracebackType
from typing import Any, Dict, Iterable, List, Optional, Type

from herald_sim import __version__
from herald_sim.bags.tf import tf_from_odometry
from herald_sim.ros.interface import (
    COMPRESSIONS, CUSTOM_DATA_PREFIX, QosProfile, TF_QOS, TF_TOPIC, TF_TYPE)
from rosbags.interfaces import (
    Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

_UNSET = QosTime(sec=0, nsec=0)


def rosbags_qos(profile: QosProfile) -> Qos:
    """Return a QoS profile as rosbags' Qos (for metadata.yaml's offered_qos_profiles)."""
    return Qos(QosHistory.KEEP_ALL if profile.keep_all else QosHistory.KEEP_LAST,
               profile.depth,
               QosReliability.RELIABLE if profile.reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if profile.transient_local
               else QosDurability.VOLATILE,
               _UNSET, _UNSET, QosLiveliness.AUTOMATIC, _UNSET, False)


def custom_data(setup: Dict[str, Any]) -> Dict[str, str]:
    """Return a run's custom_data entries: scenario, its resolved setup, model version."""
    data = {'scenario': str(setup.get('name', '')), 'scenario_setup': json.dumps(setup),
            'model_version': __version__}
    return {CUSTOM_DATA_PREFIX + key: value for key, value in data.items()}


class BagWriter:
    """A bag being written; a context manager that closes it (complete) on leaving."""

    def __init__(self, path: Path, compression: str = 'none', tf_from_odom: str = '') -> None:
        """
        Create the bag at ``path`` (which must not exist).

        ``tf_from_odom`` names the odometry topic whose messages also go to /tf as
        odom -> base_link transforms ('' for none).
        """
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression {compression!r}: expected one of {COMPRESSIONS}')
        self.path = Path(path)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == 'zstd':
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self._connections: Dict[str, Any] = {}
        self.counts: Dict[str, int] = {}
        self.tf_from_odom = tf_from_odom
        """The odometry topic whose messages also go to /tf ('' for none)."""
        self._open = False

    def start(self) -> None:
        """Create the bag directory and its MCAP file."""
        self._writer.open()
        self._open = True

    def add_topic(self, topic: str, msgtype: str, offered: Iterable[Qos]) -> None:
        """Add a connection (and the /tf one beside the odometry topic)."""
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore, offered_qos_profiles=list(offered))
        self.counts[topic] = 0
        if topic == self.tf_from_odom and TF_TOPIC not in self._connections:
            self.add_topic(TF_TOPIC, TF_TYPE, [rosbags_qos(TF_QOS)])

    @property
    def topics(self) -> List[str]:
        """Return the topics of the bag."""
        return list(self._connections)

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Write a serialized (CDR) message with log time ``stamp_ns``."""
        self._writer.write(self._connections[topic], stamp_ns, data)
        self.counts[topic] += 1
        if topic == self.tf_from_odom:
            self._writer.write(self._connections[TF_TOPIC], stamp_ns, tf_from_odometry(data))
            self.counts[TF_TOPIC] += 1

    def set_custom_data(self, data: Dict[str, str]) -> None:
        """Store key-value entries in metadata.yaml's custom_data."""
        for key, value in data.items():
            self._writer.set_custom_data(key, value)

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml: the bag is complete."""
        if self._open:
            self._open = False
            self._writer.close()

    def __enter__(self) -> 'BagWriter':
        self.start()
        return self

    def __exit__(self, kind: Optional[Type[BaseException]], error: Optional[BaseException],
                 trace: Optional[TracebackType]) -> None:
        self.close()
