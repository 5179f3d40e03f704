"""
Read a run's bag (live recorder or offline writer) back into its ``RunSeries`` and summary.

The sample times are the odom header stamps up to the first status that reports the
run over; the last one is replaced by the model time that status gives (the capsize
is interpolated between two ticks).  Heel, water, moments and rudder come from their
Float64 topics at the same sim times; position, yaw rate and speed from odom,
converted back with ``herald_sim.ros.frames``.  The setup (and so W GM) comes from the
bag's custom_data.  Pure rosbags: no ROS middleware needed.
"""

import json
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

from herald_sim.analysis.run_files import restoring_scale_n_m
from herald_sim.analysis.series import RunSeries
from herald_sim.analysis.summary import summarise
from herald_sim.config import ConfigError
from herald_sim.ros import frames
from herald_sim.ros.interface import CUSTOM_DATA_PREFIX, FLOAT_TOPICS, STATUS_TOPIC, StatusKey
from herald_sim.runtime.loop import CAPSIZED, ERROR, FINISHED
from herald_sim.runtime.timeline import NANOSECONDS
import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
import yaml


class BagError(ConfigError):
    """A bag cannot be read back as a herald_sim run; the message says why."""

    def __init__(self, bag: Path, problem: str) -> None:
        super().__init__(str(bag), '(bag)', problem)


def custom_data(bag: Path) -> Dict[str, str]:
    """Return the herald_sim entries of a bag's custom_data, without their prefix."""
    try:
        with open(Path(bag) / 'metadata.yaml', encoding='utf-8') as stream:
            info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    except (OSError, yaml.YAMLError, KeyError, TypeError, UnicodeDecodeError) as error:
        raise BagError(bag, f'no readable metadata.yaml ({error})') from None
    return {key[len(CUSTOM_DATA_PREFIX):]: value
            for key, value in (info.get('custom_data') or {}).items()
            if key.startswith(CUSTOM_DATA_PREFIX)}


def _stamp_ns(header: Any) -> int:
    return header.stamp.sec * NANOSECONDS + header.stamp.nanosec


EndStatus = Optional[Tuple[int, Dict[str, str]]]
"""The stamp and values of the first status that reports the run over, if any."""


Odometry = Dict[int, tuple]
Floats = Dict[str, Dict[int, float]]


def _read(bag: Path, namespace: str) -> Tuple[Odometry, Floats, EndStatus]:
    """Return (odom rows by stamp, float values by topic and stamp, the end status)."""
    prefix = namespace.rstrip('/') + '/'
    typestore = get_typestore(Stores.ROS2_JAZZY)
    odom: Dict[int, tuple] = {}
    floats: Dict[str, Dict[int, float]] = {topic: {} for topic in FLOAT_TOPICS}
    end: EndStatus = None
    with Reader(bag) as reader:
        for connection, log_ns, raw in reader.messages():
            topic = connection.topic[len(prefix):]
            msg: Any
            if topic in floats:
                msg = typestore.deserialize_cdr(raw, connection.msgtype)
                floats[topic][log_ns] = msg.data
            elif topic == 'odom':
                msg = typestore.deserialize_cdr(raw, connection.msgtype)
                pose, twist = msg.pose.pose, msg.twist.twist
                odom[_stamp_ns(msg.header)] = (
                    pose.position.x, pose.position.y, pose.position.z,
                    pose.orientation.x, pose.orientation.y, pose.orientation.z,
                    pose.orientation.w, twist.linear.x, twist.linear.y, twist.linear.z,
                    twist.angular.x, twist.angular.y, twist.angular.z)
            elif connection.topic == STATUS_TOPIC and end is None:
                msg = typestore.deserialize_cdr(raw, connection.msgtype)
                status = {pair.key: pair.value for pair in msg.status[0].values}
                if status.get(StatusKey.STATE) in (CAPSIZED, FINISHED, ERROR):
                    end = (_stamp_ns(msg.header), status)
    return odom, floats, end


def _seconds(status: Dict[str, str], key: str) -> Optional[float]:
    return float(status[key]) if status.get(key) else None


def read_bag(bag: Path, namespace: str = '/') -> Tuple[Dict[str, Any], RunSeries]:
    """Return the summary and the series of the run recorded in ``bag``."""
    bag = Path(bag)
    info = custom_data(bag)
    if 'scenario_setup' not in info:
        raise BagError(bag, 'no herald_sim scenario in the custom_data of metadata.yaml')
    setup = json.loads(info['scenario_setup'])
    odom, floats, end = _read(bag, namespace)
    stamps = sorted(s for s in odom if end is None or s <= end[0])
    if not stamps:
        raise BagError(bag, 'no odom messages')
    columns = np.array([odom[s] for s in stamps]).T
    position = frames.Vector(*columns[0:3])
    quaternion = frames.Quaternion(*columns[3:7])
    linear, angular = frames.Vector(*columns[7:10]), frames.Vector(*columns[10:13])
    heel_rad, heading = frames.heel_and_heading(quaternion)
    u, v, r, _ = frames.model_rates(linear, angular, heel_rad)
    north, east = frames.model_position(position)
    values = {}
    for topic, by_stamp in floats.items():
        missing = [s for s in stamps if s not in by_stamp]
        if missing:
            raise BagError(bag, f'{namespace}{topic} has no message at sim time '
                                f'{missing[0] / NANOSECONDS:.3f} s')
        values[topic] = np.array([by_stamp[s] for s in stamps])
    origin_ns = stamps[0]
    time_s = (np.array(stamps) - origin_ns) / NANOSECONDS
    status = end[1] if end is not None else {}
    if end is not None:
        time_s[-1] = float(status[StatusKey.MODEL_TIME])
    series = RunSeries(
        name=info.get('scenario', setup.get('name', '')), time_s=time_s, u_m_s=u, v_m_s=v,
        yaw_rate_rad_s=r, heel_rad=values['heel'], heading_rad=np.unwrap(heading),
        north_m=north, east_m=east, water_kg=values['water_on_deck'],
        roll_water_n_m=values['moments/water'], roll_turning_n_m=values['moments/turning'],
        roll_restoring_n_m=values['moments/restoring'],
        rudder_rad=frames.model_rudder_from_ros(values['rudder_angle']),
        restoring_scale_n_m=restoring_scale_n_m(setup),
        capsized=status.get(StatusKey.STATE) == CAPSIZED,
        capsize_time_s=_seconds(status, StatusKey.CAPSIZE_TIME),
        ingress_stop_s=_seconds(status, StatusKey.INGRESS_STOP_TIME),
        setup=setup, error=status.get(StatusKey.ERROR, ''))
    result = summarise(series)
    result['model_version'] = info.get('model_version', '?')
    return result, series
