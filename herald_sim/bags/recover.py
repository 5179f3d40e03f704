"""
``herald-sim bag recover DIR``: make a complete bag of what a killed or failed writer left.

A recorder that was killed (SIGKILL, a crash, a power cut) or stopped by a full disk
leaves its MCAP file without a summary and footer, and no metadata.yaml: rosbags reads
nothing of it.  Everything up to the last complete chunk is still there
(``herald_sim.bags.writer`` writes each chunk as soon as it ends).  ``recover`` reads
the file record by record with the ``mcap`` package's stream reader, checking each
chunk's CRC, stops at the first record that is cut off or damaged, and writes what it
read as a new bag through ``BagWriter`` (same topics, types, offered QoS and message
log times; custom_data from the ``herald_sim`` metadata record) beside the old one.
The new MCAP then replaces the old file and metadata.yaml is written: until that
moment the original is untouched, so a failed recovery (a full disk again) loses
nothing.  It needs free space for a copy of the bag.
"""

from dataclasses import dataclass, field
import os
from pathlib import Path
import shutil
import struct
from typing import Dict, Optional

from herald_sim.bags.writer import BagWriter, HERALD_METADATA
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2.metadata import parse_qos
import yaml
import zstandard

RECORD_SIZE_LIMIT = 1 << 28
"""Longest record read (256 MiB): a damaged length field must not exhaust memory."""
WORK_DIR = '.recovering'


class RecoveryError(RuntimeError):
    """A bag directory cannot be recovered; the message says why."""


@dataclass
class Recovery:
    """What a recovery found and wrote."""

    bag: Path
    rebuilt: bool = False
    """Whether the bag was rebuilt (False: it was complete already)."""
    messages: Dict[str, int] = field(default_factory=dict)
    """Messages recovered per topic."""
    stopped_at: str = ''
    """Why reading stopped before the end of the file ('' if the file was complete)."""
    end_ns: Optional[int] = None
    """Log time of the last message recovered."""


def bag_file(bag: Path) -> Path:
    """Return the one MCAP file of a bag directory."""
    if not bag.is_dir():
        raise RecoveryError(f'{bag}: not a directory')
    files = sorted(bag.glob('*.mcap'))
    if len(files) != 1:
        raise RecoveryError(f'{bag}: expected one .mcap file, found {len(files)}')
    return files[0]


def _copy(source: Path, writer: BagWriter, recovery: Recovery) -> Dict[str, str]:
    """Copy every readable message of ``source`` into ``writer``; return the custom_data."""
    schemas: Dict[int, Schema] = {}
    topics: Dict[int, str] = {}
    herald: Dict[str, str] = {}
    with open(source, 'rb') as stream:
        reader = StreamReader(stream, validate_crcs=True, record_size_limit=RECORD_SIZE_LIMIT)
        try:
            for record in reader.records:
                if isinstance(record, Message):
                    topic = topics.get(record.channel_id)
                    if topic is not None:
                        writer.write(topic, record.log_time, record.data)
                        recovery.end_ns = max(recovery.end_ns or 0, record.log_time)
                elif isinstance(record, Channel) and record.id not in topics:
                    schema = schemas.get(record.schema_id)
                    if schema is None:
                        raise RecoveryError(f'{source}: channel {record.topic} has no schema')
                    qos = record.metadata.get('offered_qos_profiles') or '[]'
                    writer.add_topic(record.topic, schema.name, parse_qos(qos))
                    topics[record.id] = record.topic
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Metadata) and record.name == HERALD_METADATA:
                    herald = dict(record.metadata)
        except (McapError, ValueError, struct.error, UnicodeDecodeError,
                zstandard.ZstdError) as error:
            recovery.stopped_at = f'{type(error).__name__} {error}'.strip()
    if not topics:
        raise RecoveryError(f'{source}: no channel could be read'
                            + (f' ({recovery.stopped_at})' if recovery.stopped_at else ''))
    return herald


def _complete(bag: Path) -> bool:
    """Whether the bag has a metadata.yaml and an MCAP file with a footer."""
    if not (bag / 'metadata.yaml').is_file():
        return False
    with open(bag_file(bag), 'rb') as stream:
        stream.seek(0, os.SEEK_END)
        if stream.tell() < 8 + 37:
            return False
        stream.seek(-8, os.SEEK_END)
        return stream.read(8) == b'\x89MCAP0\r\n'


def recover(bag: Path) -> Recovery:
    """
    Rebuild ``bag`` (a directory) into a complete bag; return what was recovered.

    A bag that is already complete is left as it is (``rebuilt`` False).

    :raises RecoveryError: if there is nothing to recover from or it cannot be written.
    """
    bag = Path(bag)
    source = bag_file(bag)
    recovery = Recovery(bag)
    if _complete(bag):
        return recovery
    work = bag / WORK_DIR
    shutil.rmtree(work, ignore_errors=True)
    target = work / bag.name
    try:
        with BagWriter(target) as writer:
            writer.set_custom_data(_copy(source, writer, recovery))
        os.replace(target / f'{bag.name}.mcap', source.with_name(f'{bag.name}.mcap'))
        if source.name != f'{bag.name}.mcap':
            source.unlink()
        os.replace(target / 'metadata.yaml', bag / 'metadata.yaml')
    except OSError as error:
        raise RecoveryError(f'{bag}: cannot write the recovered bag: {error}') from None
    except (yaml.YAMLError, ValueError, KeyError) as error:
        raise RecoveryError(f'{source}: unreadable channel: {error}') from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
    recovery.messages = {topic: writer.counts[topic] for topic in writer.topics}
    recovery.rebuilt = True
    return recovery
