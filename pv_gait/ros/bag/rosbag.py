"""rosbag2-compatible MCAP bags: writing, reading, recovering. No ROS runtime needed.

A bag is a directory with ``metadata.yaml`` (rosbag2 metadata version 9) and
``<name>_0.mcap``: MCAP profile ``ros2``, one schema per message type
(encoding ``ros2msg``, the full definition text with every dependency in
rosbag2's concatenated format), one channel per topic (message encoding
``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``), the
serialized messages as received, and a ``rosbag2`` metadata record. The MCAP
container is written by the ``mcap`` library, in chunks: everything up to the
last complete chunk survives a crash and :func:`recover` gets it back.
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.reader import SeekingReader, breakup_chunk
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

ROSBAG2_VERSION = 9
#: Largest MCAP record read (chunks here are 64 KiB; rosbag2's are at most a few MiB).
RECORD_SIZE_LIMIT = 256 * 2**20
ROS_DISTRO = "jazzy"
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string", "wstring"}
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_SEPARATOR = "=" * 80


class BagError(ValueError):
    """A bag that cannot be read or written as asked."""


# -- message definitions -------------------------------------------------------------

def _share_dirs() -> list[Path]:
    dirs = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs.append(Path(sys.prefix) / "share")
    return dirs


def _interface_file(package: str, name: str, suffix: str) -> Path:
    for share in _share_dirs():
        path = share / package / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise BagError(f"no definition of {package}/msg/{name} ({suffix}) in {[str(d) for d in _share_dirs()]}")


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f"not a message type name: {type_name!r}")


def message_definition(type_name: str) -> str:
    """Full .msg text of ``type_name`` with its dependencies, concatenated as rosbag2 does:
    the type's own text, then depth-first for every new dependency a line of 80 '=',
    ``MSG: pkg/Type`` and its text."""
    seen: set[str] = set()

    def text_of(name: str) -> str:
        package, short = _split(name)
        body = _interface_file(package, short, ".msg").read_text()
        deps = set()
        for match in _FIELD_TYPE.finditer(body):
            token = match.group(1)
            if token in _PRIMITIVES:
                continue
            deps.add(token if "/" in token else f"{package}/{token}")
        out = body
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{_SEPARATOR}\nMSG: {dep}\n" + text_of(dep)
        return out

    return text_of(type_name)


def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash of ``type_name`` (from the interface's .json)."""
    package, short = _split(type_name)
    data = json.loads(_interface_file(package, short, ".json").read_text())
    wanted = f"{package}/msg/{short}"
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == wanted:
            return entry["hash_string"]
    raise BagError(f"no type hash for {wanted}")


# -- QoS serialization (rosbag2's offered_qos_profiles) -------------------------------

_FOREVER = {"sec": 9223372036, "nsec": 854775807}


def qos_profiles_yaml(profiles: list[dict]) -> str:
    """offered_qos_profiles as rosbag2 (version >= 9) writes it: a YAML list of profiles."""
    full = []
    for p in profiles:
        full.append({"history": p.get("history", "keep_last"), "depth": int(p.get("depth", 10)),
                     "reliability": p.get("reliability", "reliable"), "durability": p.get("durability", "volatile"),
                     "deadline": dict(_FOREVER), "lifespan": dict(_FOREVER), "liveliness": "automatic",
                     "liveliness_lease_duration": dict(_FOREVER), "avoid_ros_namespace_conventions": False})
    return yaml.safe_dump(full, sort_keys=False)


# -- writing --------------------------------------------------------------------------

@dataclass
class _Topic:
    name: str
    type: str
    qos: str
    hash: str
    channel: int
    count: int = 0


class BagWriter:
    """Write a rosbag2 MCAP bag; call :meth:`close` to finalise it (summary, metadata.yaml).

    Args:
        directory: the bag directory (created; must not exist or be empty).
        chunk_size: bytes per MCAP chunk; a crash loses at most the open chunk.
    """

    def __init__(self, directory: "str | Path", chunk_size: int = 64 * 1024) -> None:
        self.directory = Path(directory)
        if self.directory.exists() and any(self.directory.iterdir()):
            raise BagError(f"bag directory {self.directory} exists and is not empty")
        self.directory.mkdir(parents=True, exist_ok=True)
        self.file_name = f"{self.directory.name}_0.mcap"
        self._stream = (self.directory / self.file_name).open("wb")
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="pv_gait recorder")
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, _Topic] = {}
        self.start_ns: "int | None" = None
        self.end_ns = 0
        self.closed = False

    def add_topic(self, topic: str, type_name: str, qos_yaml: str, topic_type_hash: "str | None" = None) -> None:
        """Declare a topic before writing messages on it."""
        if topic in self.topics:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=message_definition(type_name).encode())
        digest = topic_type_hash or type_hash(type_name)
        channel = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos_yaml, "topic_type_hash": digest})
        self.topics[topic] = _Topic(topic, type_name, qos_yaml, digest, channel)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: "int | None" = None) -> None:
        """Append one serialized (CDR) message as received."""
        entry = self.topics.get(topic)
        if entry is None:
            raise BagError(f"topic {topic!r} was not added to the bag")
        entry.count += 1
        self._writer.add_message(entry.channel, log_time=log_time_ns, data=bytes(data),
                                 publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                                 sequence=entry.count)
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)

    def metadata(self) -> dict:
        """The rosbag2_bagfile_information of this bag."""
        start = self.start_ns or 0
        duration = max(0, self.end_ns - start)
        total = sum(t.count for t in self.topics.values())
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": t.hash},
                 "message_count": t.count}
                for t in self.topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": total}],
            "custom_data": {},
            "ros_distro": ROS_DISTRO,
        }

    def close(self) -> Path:
        """Finish the MCAP file (summary and index) and write metadata.yaml atomically."""
        if self.closed:
            return self.directory
        info = self.metadata()
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False)})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        write_metadata_yaml(self.directory, info)
        self.closed = True
        return self.directory


def write_metadata_yaml(directory: Path, info: dict) -> None:
    """metadata.yaml of a bag directory, written to a temporary file then renamed."""
    tmp = directory / "metadata.yaml.tmp"
    with tmp.open("w") as fh:
        yaml.safe_dump({"rosbag2_bagfile_information": info}, fh, sort_keys=False)
        fh.flush()
        os.fsync(fh.fileno())
    tmp.replace(directory / "metadata.yaml")


# -- reading ----------------------------------------------------------------------------

@dataclass(frozen=True)
class BagMessage:
    """One recorded message."""

    topic: str
    type: str
    data: bytes
    log_time_ns: int


def bag_file(path: "str | Path") -> Path:
    """The .mcap file of a bag directory (or the file itself)."""
    path = Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise BagError(f"no bag at {path}")
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"bag directory {path} has no .mcap file")
    return files[0]


def read_messages(path: "str | Path", topics: "set[str] | None" = None) -> Iterator[BagMessage]:
    """Messages of a finalised bag in log-time order; BagError if it is damaged (see recover)."""
    file = bag_file(path)
    try:
        with file.open("rb") as fh:
            # CRCs checked and records capped in size, so damage is an error, never garbage
            # or a huge allocation.
            reader = SeekingReader(fh, validate_crcs=True, record_size_limit=RECORD_SIZE_LIMIT)
            for schema, channel, message in reader.iter_messages(topics=list(topics) if topics else None,
                                                                 log_time_order=True):
                yield BagMessage(channel.topic, schema.name if schema else "", message.data, message.log_time)
    except Exception as exc:  # the container library raises many kinds on damaged input
        raise BagError(f"cannot read {file}: {type(exc).__name__}: {exc} "
                       "(a damaged or cut bag can be recovered: pv-gait bag recover)") from None


# -- recovery ---------------------------------------------------------------------------

@dataclass
class RecoveryReport:
    """What :func:`recover` found in a damaged bag."""

    source: Path
    output: Path
    messages: Counter = field(default_factory=Counter)
    chunks: int = 0
    bytes_total: int = 0
    bytes_used: int = 0
    error: str = ""
    unreadable: Counter = field(default_factory=Counter)
    """Messages left out per topic because its schema record names no known message type (a
    damaged schema: schema records are not CRC-checked outside chunks)."""

    def lines(self) -> list[str]:
        lost = self.bytes_total - self.bytes_used
        out = [f"recovered {sum(self.messages.values())} messages in {self.chunks} complete chunks from {self.source}",
               f"  into {self.output}"]
        out += [f"  {topic}: {n}" for topic, n in sorted(self.messages.items())]
        out += [f"  left out, unknown message type: {topic}: {n}" for topic, n in sorted(self.unreadable.items())]
        out.append(f"  lost: the last {lost} of {self.bytes_total} bytes (" + (self.error or "no damage found") + ")")
        return out


def _flat(record: object) -> list:
    """The records of a chunk (its CRC checked: raises if it is damaged), or the record itself."""
    return breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]


def recover(path: "str | Path", output: "str | Path | None" = None) -> RecoveryReport:
    """Copy every message of the complete records of a (truncated or damaged) bag into a
    new finalised bag directory, and say what was recovered and what was lost."""
    source = bag_file(path)
    if not is_mcap(source):
        raise BagError(f"{source} is not an MCAP file (no MCAP magic at its start): nothing to recover")
    out_dir = Path(output) if output else source.parent.with_name(source.parent.name + "_recovered")
    report = RecoveryReport(source, out_dir, bytes_total=source.stat().st_size)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    pending: list[tuple[Channel, Message]] = []
    def take(record: object) -> None:
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message) and record.channel_id in channels:
            pending.append((channels[record.channel_id], record))

    with source.open("rb") as fh:
        reader = StreamReader(fh, emit_chunks=True, validate_crcs=True, record_size_limit=RECORD_SIZE_LIMIT)
        try:
            for record in reader.records:
                for item in _flat(record):  # raises if a chunk is damaged
                    take(item)
                report.chunks += isinstance(record, Chunk)
                report.bytes_used = fh.tell()
        except Exception as exc:  # any parse failure marks where the damage starts
            report.error = f"{type(exc).__name__}: {exc}".strip() or type(exc).__name__
    # Messages come out of a chunk only when the whole chunk was read, so all of
    # `pending` is intact. Re-write them into a finalised bag.
    writer = BagWriter(out_dir)
    for channel, message in pending:
        schema = schemas.get(channel.schema_id)
        if channel.topic in report.unreadable:
            report.unreadable[channel.topic] += 1
            continue
        if channel.topic not in writer.topics:
            try:
                writer.add_topic(channel.topic, schema.name if schema else "",
                                 channel.metadata.get("offered_qos_profiles", ""),
                                 channel.metadata.get("topic_type_hash") or None)
            except BagError:  # the type name itself is damaged: its messages cannot be described
                report.unreadable[channel.topic] += 1
                continue
        writer.write(channel.topic, message.data, message.log_time, message.publish_time)
        report.messages[channel.topic] += 1
    writer.close()
    return report


MCAP_MAGIC = b"\x89MCAP0\r\n"


def is_mcap(file: Path) -> bool:
    """True if ``file`` starts with the MCAP magic bytes."""
    with file.open("rb") as fh:
        return fh.read(len(MCAP_MAGIC)) == MCAP_MAGIC


def check_bag(path: "str | Path") -> list[str]:
    """Problems of a bag directory, [] for a sound one: metadata.yaml readable, the MCAP file
    read to its footer with every CRC checked (chunks and data section), and the messages per
    topic equal to what metadata.yaml says. A bag cut off or damaged is reported, not trusted."""
    problems: list[str] = []
    try:
        info = bag_info(path)
    except BagError as exc:
        return [str(exc)]
    file = bag_file(path)
    if not is_mcap(file):
        return [f"{file} is not an MCAP file"]
    counts: Counter = Counter()
    channels: dict[int, str] = {}
    footer = False
    with file.open("rb") as fh:
        reader = StreamReader(fh, emit_chunks=True, validate_crcs=True, record_size_limit=RECORD_SIZE_LIMIT)
        try:
            for record in reader.records:
                for item in _flat(record):
                    if isinstance(item, Channel):
                        channels[item.id] = item.topic
                    elif isinstance(item, Message):
                        counts[channels.get(item.channel_id, f"channel {item.channel_id}")] += 1
                    elif isinstance(item, Footer):
                        footer = True
        except Exception as exc:  # where the damage starts
            problems.append(f"{file} is damaged or cut off after {fh.tell()} of {file.stat().st_size} bytes "
                            f"({type(exc).__name__}: {exc}); pv-gait bag recover gets back the complete chunks")
    if not footer and not problems:
        problems.append(f"{file} has no footer: the recording was not finalised (pv-gait bag recover)")
    expected = {t["topic_metadata"]["name"]: int(t["message_count"]) for t in info.get("topics_with_message_count", [])}
    for topic in sorted(set(expected) | set(counts)):
        if expected.get(topic, 0) != counts.get(topic, 0):
            problems.append(f"{topic}: metadata.yaml says {expected.get(topic, 0)} messages, the file holds "
                            f"{counts.get(topic, 0)}")
    if int(info.get("message_count", -1)) != sum(counts.values()):
        problems.append(f"metadata.yaml says {info.get('message_count')} messages in all, the file holds "
                        f"{sum(counts.values())}")
    return problems


def bag_info(path: "str | Path") -> dict:
    """metadata.yaml of a bag directory as a dict (BagError if missing or malformed)."""
    meta = Path(path) / "metadata.yaml"
    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, TypeError, KeyError) as exc:
        raise BagError(f"cannot read {meta}: {exc}") from None
    return info


def now_ns() -> int:
    """Wall-clock time in ns (the receive time rosbag2 records)."""
    return time.time_ns()
