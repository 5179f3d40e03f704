"""
Read a run's bag (written by ``herald_sim.ros.recorder``) back into a ``RunSeries``.

The sample times are the odom header stamps up to the first status that reports the
run over (capsize or end time); from there on the simulator repeats its final state,
so that state is kept once, at the model time the status gives (the capsize time).
Heel, water, moments and rudder come from their Float64 topics at the same sim times;
position, yaw rate and speed from odom, converted back with ``herald_sim.frames``.
The restoring scale W GM comes from the scenario recorded in the bag's custom_data.
"""

import json
from pathlib import Path
from typing import Dict, Optional, Tuple

from herald_sim import frames
from herald_sim.model.units import TONNE_KG
from herald_sim.ros.names import CAPSIZED, CUSTOM_DATA_PREFIX, FINISHED, FLOAT_TOPICS, STATUS_TOPIC
from herald_sim.series import RunSeries
import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
import yaml


def custom_data(bag: Path) -> Dict[str, str]:
    """Return the herald_sim entries of a bag's custom_data, without their prefix."""
    with open(Path(bag) / 'metadata.yaml', encoding='utf-8') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    return {key[len(CUSTOM_DATA_PREFIX):]: value
            for key, value in (info.get('custom_data') or {}).items()
            if key.startswith(CUSTOM_DATA_PREFIX)}


def restoring_scale_n_m(setup: dict) -> float:
    """Return W GM of a scenario setup as ``config.scenario_to_dict`` writes it."""
    ship = setup['model']['ship']
    return ship['mass_t'] * TONNE_KG * ship['gravity_m_s2'] * ship['gm_m']


def _stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _read(bag: Path, namespace: str):
    """Return (odom rows by stamp, float values by topic and stamp, end of the run)."""
    prefix = namespace.rstrip('/') + '/'
    typestore = get_typestore(Stores.ROS2_JAZZY)
    odom: Dict[int, tuple] = {}
    floats: Dict[str, Dict[int, float]] = {topic: {} for topic in FLOAT_TOPICS}
    end: Optional[Tuple[int, float]] = None
    with Reader(bag) as reader:
        for connection, log_ns, raw in reader.messages():
            topic = connection.topic[len(prefix):]
            if topic in floats:
                floats[topic][log_ns] = typestore.deserialize_cdr(raw, connection.msgtype).data
            elif topic == 'odom':
                msg = typestore.deserialize_cdr(raw, connection.msgtype)
                pose, twist = msg.pose.pose, msg.twist.twist
                odom[_stamp_ns(msg.header)] = (
                    pose.position.x, pose.position.y, pose.position.z,
                    pose.orientation.x, pose.orientation.y, pose.orientation.z,
                    pose.orientation.w, twist.linear.x, twist.linear.y, twist.linear.z,
                    twist.angular.x, twist.angular.y, twist.angular.z)
            elif topic == STATUS_TOPIC and end is None:
                msg = typestore.deserialize_cdr(raw, connection.msgtype)
                values = {pair.key: pair.value for pair in msg.status[0].values}
                if values['state'] in (CAPSIZED, FINISHED):
                    end = (_stamp_ns(msg.header), float(values['model time s']))
    return odom, floats, end


def series_from_bag(bag: Path, namespace: str = '/') -> RunSeries:
    """Return the run recorded in ``bag`` (simulator topics under ``namespace``)."""
    bag = Path(bag)
    info = custom_data(bag)
    if 'scenario_setup' not in info:
        raise ValueError(f'{bag}: no herald_sim scenario in the custom_data of metadata.yaml')
    odom, floats, end = _read(bag, namespace)
    stamps = sorted(s for s in odom if end is None or s <= end[0])
    if not stamps:
        raise ValueError(f'{bag}: no odom messages')
    columns = np.array([odom[s] for s in stamps]).T
    position = frames.Vector(*columns[0:3])
    quaternion = frames.Quaternion(*columns[3:7])
    linear, angular = frames.Vector(*columns[7:10]), frames.Vector(*columns[10:13])
    heel, _ = frames.heel_and_heading(quaternion)
    u, v, r, _ = frames.model_rates(linear, angular, heel)
    north, east = frames.model_position(position)
    values = {}
    for topic, by_stamp in floats.items():
        missing = [s for s in stamps if s not in by_stamp]
        if missing:
            raise ValueError(f'{bag}: {namespace}{topic} has no message at sim time '
                             f'{missing[0] / 1e9:.3f} s')
        values[topic] = np.array([by_stamp[s] for s in stamps])
    time_s = np.array(stamps) / 1e9
    if end is not None:
        time_s[-1] = end[1]
    setup = json.loads(info['scenario_setup'])
    return RunSeries(
        info.get('scenario', setup['name']), time_s, values['heel'], r, np.hypot(u, v),
        values['water_on_deck'], north, east, values['moments/water'],
        values['moments/turning'], values['moments/restoring'],
        frames.model_rudder_from_ros(values['rudder_angle']), restoring_scale_n_m(setup))
