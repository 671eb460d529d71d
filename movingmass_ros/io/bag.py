"""rosbag2 bags in MCAP: writing them so a kill loses at most a flush period, reading and recovering them.

Layout (what rosbag2, Foxglove and rosbags expect): a directory with ``metadata.yaml`` (rosbag2
version 9, storage ``mcap``, serialization ``cdr``, offered QoS profiles) and one ``.mcap`` file
(profile ``ros2``, ``ros2msg`` schemas with their dependency texts, CDR messages, log time = time
received, publish time = the message's header stamp).

Crash safety: plain rosbag2/mcap writers hold a 1 MiB chunk in memory, so a short run killed before
close leaves nothing readable. :class:`BagWriter` finishes the chunk and flushes the file every
``flush_period_s`` (0.5 s), so a SIGKILL loses at most that much; the summary and metadata.yaml of
such a bag are rebuilt by :func:`recover` from every record still readable.

Writing takes the types from this package's msg/ files registered in a rosbags typestore (no ROS
build needed). Reading decodes every topic with the definition the bag itself carries (the MCAP
schema), so a bag recorded with an older version of a message still reads, with the fields it had.
"""

from __future__ import annotations

import functools
import io
import logging
import struct
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from movingmass_ros.errors import BagError

MSG_PACKAGE = 'movingmass_interfaces'
RUN_METADATA = 'movingmass_run'
MCAP_NAME = 'run_0.mcap'


def msg_directory() -> Path:
    """This package's .msg files: the source tree's msg/, or the installed movingmass_interfaces share."""
    source = Path(__file__).resolve().parents[2] / 'msg'
    if source.is_dir():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(MSG_PACKAGE)) / 'msg'
    except (ImportError, LookupError, OSError):
        raise BagError(f'no .msg files of {MSG_PACKAGE}: not in a source tree and not installed') from None


def typestore() -> Typestore:
    """A rosbags typestore of ROS 2 Jazzy plus this package's messages."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for path in sorted(msg_directory().glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{MSG_PACKAGE}/msg/{path.stem}'))
    store.register(types)
    return store


_log = logging.getLogger(__name__)

_ours = functools.lru_cache(maxsize=1)(typestore)
"""The typestore of this package's messages, built once (bags whose connections carry no definition)."""


@functools.lru_cache(maxsize=8)
def _carrying(definitions: tuple[tuple[str, str], ...]) -> Typestore:
    """A typestore of ROS 2 Jazzy plus the (type, .msg definition) pairs a bag carries. One per set of
    definitions: the bags of one recorder carry the same, and rosbags parses each definition and compiles
    each type's decoder once per store (0.35 s of the 0.43 s of reading one passage bag of the demo)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    for msgtype, data in definitions:
        store.register(get_types_from_msg(data, msgtype))
    return store


def header_stamp_ns(data: bytes) -> int | None:
    """The stamp of a CDR message whose first field is a builtin_interfaces/Time (a std_msgs/Header or
    rosgraph_msgs/Clock): int32 sec and uint32 nanosec after the 4-byte encapsulation header."""
    if len(data) < 12:
        return None
    little = data[1] & 1
    sec, nsec = struct.unpack('<iI' if little else '>iI', data[4:12])
    return sec * 1_000_000_000 + nsec


def header_tick(data: bytes) -> int | None:
    """The ``tick`` of a CDR message that starts with std_msgs/Header then uint64 tick (BeamDeflection,
    ModalState, ShakerCommand, ShakerStatus): after the stamp and the frame_id string, aligned to 8."""
    if len(data) < 16:
        return None
    little = data[1] & 1
    (length,) = struct.unpack('<I' if little else '>I', data[12:16])
    pos = 12 + length                     # relative to the CDR data, which starts after 4 bytes
    pos += -pos % 8
    if len(data) < 4 + pos + 8:
        return None
    (tick,) = struct.unpack('<Q' if little else '>Q', data[4 + pos:12 + pos])
    return tick


_QOS_DEFAULTS: dict[str, Any] = {
    'history': 'keep_last', 'depth': 10, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0}, 'liveliness': 'automatic',
    'liveliness_lease_duration': {'sec': 0, 'nsec': 0}, 'avoid_ros_namespace_conventions': False,
}


def qos_profile(partial: Mapping[str, Any]) -> dict[str, Any]:
    """A QoS profile in rosbag2 v9's metadata form: the given keys, rosbag2's defaults for the rest
    (readers such as rosbags require every key)."""
    unknown = set(partial) - set(_QOS_DEFAULTS)
    if unknown:
        raise BagError(f'unknown QoS keys {sorted(unknown)}; expected some of {sorted(_QOS_DEFAULTS)}')
    return {**_QOS_DEFAULTS, **partial}


def qos_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """rosbag2 v9's serialized offered_qos_profiles."""
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False).strip()


@dataclass
class _Topic:
    name: str
    msgtype: str
    qos: list[dict[str, Any]]
    rihs01: str
    channel_id: int
    count: int = 0


@dataclass
class BagWriter:
    """A rosbag2 (v9) bag in MCAP, flushed periodically.

    Args:
        directory: the bag directory (created; must not exist yet).
        store: the typestore with every type to be written.
        flush_period_s: finish the chunk and flush the file at least this often.

    Raises:
        BagError: the directory exists or cannot be created.
    """

    directory: Path
    store: Typestore = field(default_factory=typestore)
    flush_period_s: float = 0.5

    def __post_init__(self) -> None:
        try:
            self.directory.mkdir(parents=True, exist_ok=False)
            self._file = (self.directory / MCAP_NAME).open('wb')
        except FileExistsError:
            raise BagError(f'{self.directory} exists already, not overwriting') from None
        except OSError as err:
            raise BagError(f'cannot create the bag {self.directory}: {err.strerror}') from None
        self._writer = Writer(self._file, compression=CompressionType.NONE)
        self._writer.start(profile='ros2', library='movingmass_ros')
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, _Topic] = {}
        self._last_flush = time.monotonic()
        self.first_ns: int | None = None
        self.last_ns = 0
        self.closed = False

    def add_topic(self, name: str, msgtype: str, qos: Sequence[Mapping[str, Any]]) -> None:
        """Register a topic (once) with its type and the QoS profiles its publishers offer (see
        :func:`qos_profile`)."""
        if name in self.topics:
            raise BagError(f'topic {name!r} added twice to {self.directory}')
        qos = [qos_profile(q) for q in qos]
        if msgtype not in self._schemas:
            text, _ = self.store.generate_msgdef(msgtype, ros_version=2)
            self._schemas[msgtype] = self._writer.register_schema(msgtype, 'ros2msg', text.encode())
        rihs01 = self.store.hash_rihs01(msgtype)
        channel = self._writer.register_channel(name, 'cdr', self._schemas[msgtype],
                                                {'offered_qos_profiles': qos_yaml(qos), 'topic_type_hash': rihs01})
        self.topics[name] = _Topic(name, msgtype, [dict(q) for q in qos], rihs01, channel)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """An MCAP metadata record (e.g. the run's parameters)."""
        self._writer.add_metadata(name, dict(data))

    def write(self, topic: str, data: bytes, log_ns: int, publish_ns: int | None = None) -> None:
        """One serialized message; ``publish_ns`` defaults to the header stamp, else the log time.

        Raises:
            OSError: the file cannot be written (e.g. no space left); the caller decides what next.
        """
        t = self.topics[topic]
        if publish_ns is None:
            publish_ns = header_stamp_ns(data) if t.msgtype != 'std_msgs/msg/Empty' else None
        self._writer.add_message(t.channel_id, log_time=log_ns, data=bytes(data),
                                 publish_time=publish_ns if publish_ns is not None else log_ns, sequence=t.count)
        t.count += 1
        self.first_ns = log_ns if self.first_ns is None else min(self.first_ns, log_ns)
        self.last_ns = max(self.last_ns, log_ns)
        if time.monotonic() - self._last_flush >= self.flush_period_s:
            self.flush()

    def flush(self) -> None:
        """Finish the chunk in progress and push everything to the file."""
        self._writer.flush()
        self._last_flush = time.monotonic()

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def bytes_written(self) -> int:
        return self._file.tell()

    def close(self) -> Path:
        """Write the summary and metadata.yaml; the bag directory."""
        if not self.closed:
            self.closed = True
            self._writer.finish()
            self._file.close()
            topics = [(t.name, t.msgtype, t.qos, t.rihs01, t.count) for t in self.topics.values()]
            write_metadata(self.directory, topics, self.first_ns or 0, self.last_ns)
        return self.directory


def write_metadata(directory: Path, topics: Sequence[tuple[str, str, list[dict[str, Any]], str, int]],
                   first_ns: int, last_ns: int) -> None:
    """rosbag2 metadata.yaml, version 9, for the bag's single MCAP file."""
    count = sum(t[4] for t in topics)
    duration = max(0, last_ns - first_ns)
    info = {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': first_ns},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': name, 'type': msgtype, 'serialization_format': 'cdr',
                                'offered_qos_profiles': qos, 'type_description_hash': rihs01},
             'message_count': n}
            for name, msgtype, qos, rihs01, n in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [MCAP_NAME],
        'files': [{'path': MCAP_NAME, 'starting_time': {'nanoseconds_since_epoch': first_ns},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': {},
        'ros_distro': 'jazzy',
    }
    tmp = directory / 'metadata.yaml.tmp'
    tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
    tmp.replace(directory / 'metadata.yaml')


def bag_directory(directory: Path | str) -> Path:
    """``directory`` as a Path, checked to be an existing directory (the bag readers' first check).

    Raises:
        BagError: it does not exist, or is a file.
    """
    path = Path(directory)
    if not path.exists():
        raise BagError(f'{path}: does not exist')
    if not path.is_dir():
        raise BagError(f'{path}: not a bag directory (a rosbag2 bag is a directory with metadata.yaml)')
    return path


def _readable_records(path: Path) -> Iterator[Any]:
    """Every record of an MCAP file up to where it is truncated or damaged."""
    with path.open('rb') as f:
        data = f.read()
    reader = StreamReader(io.BytesIO(data), skip_magic=False, emit_chunks=False, validate_crcs=True)
    try:
        yield from reader.records
    except (McapError, struct.error, EOFError, ValueError, KeyError):
        return


def recover(directory: Path) -> dict[str, int]:
    """Rebuild a bag whose writer was killed: a complete, indexed MCAP and metadata.yaml from every
    record still readable. Returns messages per topic.

    Raises:
        BagError: no MCAP file in the directory, or nothing readable in it.
    """
    directory = bag_directory(directory)
    src = directory / MCAP_NAME
    if not src.is_file():
        raise BagError(f'{directory}: no {MCAP_NAME} to recover')
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    metadata: list[tuple[str, dict[str, str]]] = []
    for record in _readable_records(src):
        kind = type(record).__name__
        if kind == 'Schema':
            schemas[record.id] = record
        elif kind == 'Channel':
            channels[record.id] = record
        elif kind == 'Message' and record.channel_id in channels:
            messages.append(record)
        elif kind == 'Metadata':
            metadata.append((record.name, dict(record.metadata)))
    if not channels:
        raise BagError(f'{src}: no readable channel in the file')
    tmp = directory / f'{MCAP_NAME}.recovered'
    counts: dict[int, int] = dict.fromkeys(channels, 0)
    with tmp.open('wb') as f:
        writer = Writer(f, compression=CompressionType.NONE)
        writer.start(profile='ros2', library='movingmass_ros bag recover')
        new_schema = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in schemas.items()}
        new_channel = {cid: writer.register_channel(c.topic, c.message_encoding, new_schema.get(c.schema_id, 0),
                                                    dict(c.metadata)) for cid, c in channels.items()}
        for name, data in metadata:
            writer.add_metadata(name, data)
        for m in sorted(messages, key=lambda m: m.log_time):
            writer.add_message(new_channel[m.channel_id], log_time=m.log_time, data=m.data,
                               publish_time=m.publish_time, sequence=m.sequence)
            counts[m.channel_id] += 1
        writer.finish()
    tmp.replace(src)
    first = min((m.log_time for m in messages), default=0)
    last = max((m.log_time for m in messages), default=0)
    topics = []
    for cid, c in channels.items():
        qos = yaml.safe_load(c.metadata.get('offered_qos_profiles', '[]')) or []
        topics.append((c.topic, schemas[c.schema_id].name if c.schema_id in schemas else '', qos,
                       c.metadata.get('topic_type_hash', ''), counts[cid]))
    write_metadata(directory, topics, first, last)
    return {c.topic: counts[cid] for cid, c in channels.items()}


@dataclass(frozen=True)
class BagMessage:
    """A message read back: topic, type, log time (ns, when the recorder received it), decoded message."""

    topic: str
    msgtype: str
    log_ns: int
    msg: Any


@dataclass(frozen=True)
class RawMessage:
    """A message as stored: topic, type, log time (ns), CDR bytes."""

    topic: str
    msgtype: str
    log_ns: int
    data: bytes


def read_raw(directory: Path, topics: Sequence[str] | None = None) -> Iterator[RawMessage]:
    """The serialized messages of a bag in log-time order, read with rosbags.

    Raises:
        BagError: not a readable rosbag2 bag.
    """
    for _store, m in _read(directory, topics):
        yield m


def read_bag(directory: Path, topics: Sequence[str] | None = None) -> Iterator[BagMessage]:
    """The messages of a bag in log-time order, each decoded with the definition the bag carries for
    its type (this package's types for a topic that carries none). A message that cannot be decoded is
    left out, and how many per topic is logged as a warning with the first error (seen: rosbags 0.11
    refuses a float64[] that is empty with fields after it, which this package's nodes never publish
    but a foreign publisher's recorded message may have); the bag itself is not changed.

    Raises:
        BagError: not a readable rosbag2 bag.
    """
    from rosbags.serde import SerdeError

    undecodable: dict[str, tuple[int, str]] = {}
    try:
        for store, m in _read(directory, topics):
            try:
                msg = store.deserialize_cdr(m.data, m.msgtype)
            except (SerdeError, struct.error, ValueError, IndexError) as err:
                count, first = undecodable.get(m.topic, (0, f'{type(err).__name__}: {err}'))
                undecodable[m.topic] = (count + 1, first)
                continue
            yield BagMessage(m.topic, m.msgtype, m.log_ns, msg)
    finally:
        for topic, (count, first) in undecodable.items():
            _log.warning(f'{directory}: {count} message(s) on {topic} cannot be decoded and are left out '
                         f'(first: {first})')


def _read(directory: Path, topics: Sequence[str] | None) -> Iterator[tuple[Typestore, RawMessage]]:
    """(the typestore that decodes it, serialized message), in log-time order: the bag's own definitions
    where its connection carries them (every bag the recorder writes), this package's types otherwise."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError
    from rosbags.typesys.base import TypesysError

    directory = bag_directory(directory)
    try:
        with Reader(directory) as reader:
            carried = {c.id for c in reader.connections
                       if c.msgdef.format == MessageDefinitionFormat.MSG and bool(c.msgdef.data)}
            own = _carrying(tuple(sorted({(c.msgtype, c.msgdef.data) for c in reader.connections if c.id in carried})))
            store_of = {c.id: own if c.id in carried else _ours() for c in reader.connections}
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn, log_ns, raw in reader.messages(connections=conns):
                yield store_of[conn.id], RawMessage(conn.topic, conn.msgtype, log_ns, bytes(raw))
    except ReaderError as err:
        raise BagError(f'{directory}: {err}') from None
    except FileNotFoundError:
        raise BagError(f'{directory}: not a bag (no metadata.yaml; a bag killed before close: movingmass bag '
                       f'recover {directory})') from None
    except TypesysError as err:
        raise BagError(f'{directory}: its message definitions do not parse: {err}') from None


def bag_topics(directory: Path) -> dict[str, tuple[str, list[dict[str, Any]], int]]:
    """Topic -> (type, offered QoS profiles, message count), from the bag's metadata.yaml.

    Raises:
        BagError: no readable metadata.yaml (a bag killed before close: ``movingmass bag recover`` it).
    """
    path = bag_directory(directory) / 'metadata.yaml'
    try:
        info = yaml.safe_load(path.read_text())['rosbag2_bagfile_information']
        return {t['topic_metadata']['name']: (t['topic_metadata']['type'],
                                              list(t['topic_metadata'].get('offered_qos_profiles') or []),
                                              int(t['message_count']))
                for t in info['topics_with_message_count']}
    except FileNotFoundError:
        raise BagError(f'{directory}: no metadata.yaml (not closed? complete it with: movingmass bag recover '
                       f'{directory})') from None
    except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
        raise BagError(f'{path}: unreadable: {err}') from None


def run_metadata(directory: Path) -> dict[str, str]:
    """The bag's movingmass_run metadata record (parameters, scenario, versions).

    Raises:
        BagError: the bag has none.
    """
    path = bag_directory(directory) / MCAP_NAME
    try:
        with path.open('rb') as f:
            for record in make_reader(f).iter_metadata():
                if record.name == RUN_METADATA:
                    return dict(record.metadata)
    except (OSError, McapError) as err:
        raise BagError(f'{directory}: cannot read the MCAP file: {err}') from None
    raise BagError(f'{directory}: no {RUN_METADATA} metadata record')
