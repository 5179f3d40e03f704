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
from herald_sim.model.trajectory import heel_pause_of
from herald_sim.model.units import m_s_to_knots, TONNE_KG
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
    """Return W GM of a scenario setup as ``config.scenario_setup`` writes it."""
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
    last_status: Dict[str, str] = {}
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
            elif topic == STATUS_TOPIC:
                msg = typestore.deserialize_cdr(raw, connection.msgtype)
                last_status = {pair.key: pair.value for pair in msg.status[0].values}
                if end is None and last_status['state'] in (CAPSIZED, FINISHED):
                    end = (_stamp_ns(msg.header), float(last_status['model time s']))
    return odom, floats, end, last_status


class BagRun:
    """The run recorded in a bag, in model variables (``frames`` inverts the conversions)."""

    def __init__(self, bag: Path, namespace: str = '/') -> None:
        bag = Path(bag)
        self.info = custom_data(bag)
        if 'scenario_setup' not in self.info:
            raise ValueError(f'{bag}: no herald_sim scenario in the custom_data of metadata.yaml')
        odom, floats, end, self.last_status = _read(bag, namespace)
        stamps = sorted(s for s in odom if end is None or s <= end[0])
        if not stamps:
            raise ValueError(f'{bag}: no odom messages')
        columns = np.array([odom[s] for s in stamps]).T
        position = frames.Vector(*columns[0:3])
        quaternion = frames.Quaternion(*columns[3:7])
        linear, angular = frames.Vector(*columns[7:10]), frames.Vector(*columns[10:13])
        self.heel_rad, heading = frames.heel_and_heading(quaternion)
        self.heading_rad = np.unwrap(heading)
        self.u, self.v, self.r, self.p = frames.model_rates(linear, angular, self.heel_rad)
        self.north_m, self.east_m = frames.model_position(position)
        self.values = {}
        for topic, by_stamp in floats.items():
            missing = [s for s in stamps if s not in by_stamp]
            if missing:
                raise ValueError(f'{bag}: {namespace}{topic} has no message at sim time '
                                 f'{missing[0] / 1e9:.3f} s')
            self.values[topic] = np.array([by_stamp[s] for s in stamps])
        self.time_s = np.array(stamps) / 1e9
        if end is not None:
            self.time_s[-1] = end[1]
        self.setup = json.loads(self.info['scenario_setup'])
        self.name = self.info.get('scenario', self.setup['name'])

    def series(self) -> RunSeries:
        """Return the run's series for the figures."""
        values = self.values
        return RunSeries(
            self.name, self.time_s, values['heel'], self.r, np.hypot(self.u, self.v),
            values['water_on_deck'], self.north_m, self.east_m, values['moments/water'],
            values['moments/turning'], values['moments/restoring'],
            frames.model_rudder_from_ros(values['rudder_angle']), restoring_scale_n_m(self.setup))

    def summary(self) -> dict:
        """Return the run's summary with the keys of ``trajectory.summary``."""
        status = self.last_status

        def seconds(key: str) -> Optional[float]:
            return float(status[key]) if status.get(key) else None

        heel = self.values['heel']
        u, v = self.u[-1], self.v[-1]
        return {
            'scenario': self.name,
            'capsized': status.get('state') == CAPSIZED,
            'time_to_capsize_s': seconds('capsize time s'),
            't_end_s': float(self.time_s[-1]),
            'max_heel_deg': float(np.degrees(np.max(np.abs(heel)))),
            'heel_pause': heel_pause_of(self.time_s, heel),
            'ingress_stop_s': seconds('ingress stop time s'),
            'final': {
                'speed_kn': m_s_to_knots(float(np.hypot(u, v))),
                'surge_speed_kn': m_s_to_knots(float(u)),
                'turned_deg': float(np.degrees(self.heading_rad[-1] - self.heading_rad[0])),
                'turning_rate_deg_s': float(np.degrees(self.r[-1])),
                'drift_deg': float(np.degrees(np.arctan2(-v, u))),
                'water_t': float(self.values['water_on_deck'][-1]) / TONNE_KG,
                'heel_deg': -float(np.degrees(heel[-1])),
            },
            'options': json.loads(self.info.get('model_options', '{}')),
            'model_version': self.info.get('model_version', '?'),
        }


def series_from_bag(bag: Path, namespace: str = '/') -> RunSeries:
    """Return the run recorded in ``bag`` (simulator topics under ``namespace``)."""
    return BagRun(bag, namespace).series()
