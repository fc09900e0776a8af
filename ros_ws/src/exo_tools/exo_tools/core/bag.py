"""rosbag2 (MCAP storage) writing, reading, summary and recovery on top of rosbags and mcap. No rclpy.

- :func:`make_typestore`: the Jazzy typestore with exo_msgs (and any other installed ``pkg/msg/*.msg``) registered
  from the installed .msg files, so type hashes and schemas match rosidl's.
- :class:`BagWriter`: rosbags' ``Writer(version=9, storage_plugin=MCAP)`` with a small-chunk flush policy: a chunk
  is closed and written to the OS when it holds ``chunk_bytes`` or is ``flush_period`` old, so a recorder killed by
  SIGKILL loses at most the chunk it was filling; :func:`recover_bag` gets the rest back.
- :func:`read_bag` / :func:`read_bag_raw`: iterate a bag as ``(topic, t_ns, msg)`` for evaluation code.
- :func:`bag_summary`: topics, types, counts, duration (the ``bag_info`` tool).
"""

from __future__ import annotations

import re
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.errors import ReaderError, WriterError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ShareFinder = Callable[[str], Path]

_BUILTINS = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
             "int64", "uint64", "string", "wstring"}
#: QoS time "infinite" as rosbag2 writes it (RMW_DURATION_INFINITE split into sec/nsec).
INFINITE = QosTime(2147483647, 4294967295)


class BagError(RuntimeError):
    """A bag that cannot be written, read or recovered; the message names the file (and topic)."""


class UnknownTypeError(BagError):
    """A message type with no definition: not in the typestore, not installed as a .msg file."""


def _default_share(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError as exc:
        raise FileNotFoundError(package) from exc


# --------------------------------------------------------------------------------------------------------------
# typestore
def _msg_dependencies(text: str, package: str) -> set[str]:
    deps = set()
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        token = re.split(r"\s+", line, maxsplit=1)[0]
        if "=" in line.split(None, 1)[-1].split("#")[0] and token in _BUILTINS:
            continue  # a constant
        base = re.sub(r"\[.*\]$", "", token)
        base = re.sub(r"<=\d+$", "", base)
        if base in _BUILTINS:
            continue
        if base == "Header":
            deps.add("std_msgs/msg/Header")
        elif "/" in base:
            pkg, name = base.split("/")[0], base.split("/")[-1]
            deps.add(f"{pkg}/msg/{name}")
        else:
            deps.add(f"{package}/msg/{base}")
    return deps


def ensure_type(typestore: Any, msgtype: str, share_finder: ShareFinder = _default_share) -> None:
    """Register ``pkg/msg/Name`` (and what it uses) from ``share/<pkg>/msg/Name.msg`` unless already known."""
    pending = [msgtype]
    seen: set[str] = set()
    while pending:
        name = pending.pop()
        if name in typestore.fielddefs or name in seen:
            continue
        seen.add(name)
        parts = name.split("/")
        if len(parts) != 3 or parts[1] != "msg":
            raise UnknownTypeError(f"message type '{name}' is not of the form pkg/msg/Name")
        try:
            path = share_finder(parts[0]) / "msg" / f"{parts[2]}.msg"
        except FileNotFoundError:
            raise UnknownTypeError(f"message type '{name}': package '{parts[0]}' is not installed") from None
        if not path.is_file():
            raise UnknownTypeError(f"message type '{name}': no definition {path}")
        text = path.read_text(encoding="utf-8")
        typestore.register(get_types_from_msg(text, name))
        pending.extend(_msg_dependencies(text, parts[0]))


def make_typestore(packages: Iterable[str] = ("exo_msgs",), share_finder: ShareFinder = _default_share) -> Any:
    """Jazzy typestore plus every ``.msg`` of ``packages`` (installed share directories)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    for pkg in packages:
        try:
            msg_dir = share_finder(pkg) / "msg"
        except FileNotFoundError:
            raise UnknownTypeError(f"package '{pkg}' is not installed: cannot register its message types") from None
        texts = {f"{pkg}/msg/{p.stem}": p.read_text(encoding="utf-8") for p in sorted(msg_dir.glob("*.msg"))}
        types: dict = {}
        for name, text in texts.items():
            types.update(get_types_from_msg(text, name))
        ts.register(types)
    return ts


def register_bag_types(typestore: Any, connections: Iterable[Any]) -> None:
    """Register the definitions stored in a bag's connections for types the typestore does not know."""
    for conn in connections:
        if conn.msgtype not in typestore.fielddefs and conn.msgdef.data:
            try:
                typestore.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
            except Exception as exc:  # a broken definition in a bag: report it with the topic
                raise BagError(f"topic '{conn.topic}': cannot parse the stored definition of '{conn.msgtype}': "
                               f"{exc}") from None


# --------------------------------------------------------------------------------------------------------------
# QoS as rosbag2 stores it
def adapt_qos(profiles: list[Qos], depth: int | None = None) -> Qos:
    """One profile compatible with all offered ones (rosbag2's rule): reliable/transient-local only if all are.
    No profile at all (a bag that stored none) gives the ROS default: reliable, volatile."""
    reliable = all(p.reliability == QosReliability.RELIABLE for p in profiles)
    transient = bool(profiles) and all(p.durability == QosDurability.TRANSIENT_LOCAL for p in profiles)
    base_depth = max([p.depth for p in profiles if p.depth > 0], default=10)
    return Qos(QosHistory.KEEP_LAST, depth if depth is not None else base_depth,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient else QosDurability.VOLATILE,
               INFINITE, INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)


# --------------------------------------------------------------------------------------------------------------
# writing
@dataclass
class TopicStats:
    msgtype: str
    count: int = 0
    nbytes: int = 0


class BagWriter:
    """A rosbag2 directory (metadata.yaml + one .mcap) written through rosbags, with a bounded-loss flush policy.

    ``chunk_bytes``: a chunk is closed when its uncompressed size reaches this; ``flush_period``: a non-empty chunk
    is closed at the latest after this many seconds (call :meth:`tick` periodically). Closed chunks are handed to
    the OS at once, so a SIGKILL loses at most the open chunk.
    """

    def __init__(self, path: str | Path, typestore: Any, chunk_bytes: int = 64 * 1024, flush_period: float = 0.5,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if chunk_bytes < 1024:
            raise ValueError(f"chunk_bytes = {chunk_bytes}: must be at least 1024")
        if not flush_period > 0:
            raise ValueError(f"flush_period = {flush_period}: must be positive")
        self.path = Path(path)
        self.typestore = typestore
        self.chunk_bytes = int(chunk_bytes)
        self.flush_period = float(flush_period)
        self.clock = clock
        self.stats: dict[str, TopicStats] = {}
        self.chunks_written = 0
        self._conns: dict[str, Any] = {}
        self._writer: Writer | None = None
        self._chunk_opened = clock()

    def open(self) -> "BagWriter":
        if self.path.exists():
            raise BagError(f"output path {self.path} exists already: not overwriting (choose another path)")
        if not self.path.parent.is_dir():
            raise BagError(f"output path {self.path}: parent folder {self.path.parent} does not exist")
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f"cannot create bag {self.path}: {exc}") from None
        return self

    @property
    def is_open(self) -> bool:
        return self._writer is not None

    def has_topic(self, topic: str) -> bool:
        return topic in self._conns

    def add_topic(self, topic: str, msgtype: str, qos: list[Qos]) -> None:
        """Add a connection (idempotent per topic). Raises :class:`UnknownTypeError` for an undefined type."""
        if topic in self._conns:
            return
        assert self._writer is not None, "open() first"
        ensure_type(self.typestore, msgtype)
        self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=self.typestore,
                                                         offered_qos_profiles=qos)
        self.stats[topic] = TopicStats(msgtype)

    def write(self, topic: str, t_ns: int, data: bytes) -> None:
        assert self._writer is not None, "open() first"
        self._writer.write(self._conns[topic], int(t_ns), data)
        s = self.stats[topic]
        s.count += 1
        s.nbytes += len(data)
        if self._pending_bytes() >= self.chunk_bytes:
            self.flush()

    def _pending_bytes(self) -> int:
        storage = self._writer.storage if self._writer else None
        return storage.chunk.bio.tell() if storage is not None else 0

    def tick(self) -> None:
        """Close the open chunk if it is older than ``flush_period``."""
        if self.clock() - self._chunk_opened >= self.flush_period:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) and hand it to the OS."""
        storage = self._writer.storage if self._writer else None
        self._chunk_opened = self.clock()
        if storage is None or not storage.chunk.msgs:
            return
        storage.close_chunk()  # rosbags' McapWriter closes chunks only at 1 MiB or at close; done here sooner
        storage.bio.flush()
        self.chunks_written += 1

    def close(self) -> None:
        """Write the summary, the footer and metadata.yaml: a complete bag."""
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        writer.close()

    @property
    def message_count(self) -> int:
        return sum(s.count for s in self.stats.values())


# --------------------------------------------------------------------------------------------------------------
# reading
@dataclass(frozen=True, slots=True)
class BagMessage:
    topic: str
    t_ns: int
    msg: Any


@dataclass(frozen=True, slots=True)
class RawBagMessage:
    topic: str
    msgtype: str
    t_ns: int
    data: bytes


def _open_reader(path: str | Path) -> Reader:
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag {path} does not exist")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        hint = (f" (its recorder was killed? run: bag_recover {path})" if list(path.glob("*.mcap"))
                else " (not a rosbag2 bag)")
        raise BagError(f"cannot open bag {path}: no metadata.yaml{hint}")
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError as exc:
        raise BagError(f"cannot open bag {path}: {exc}") from None
    except Exception as exc:  # rosbags raises plain errors (KeyError, struct.error, ...) on damaged files
        raise BagError(f"cannot open bag {path}: damaged or not a rosbag2 bag ({type(exc).__name__}: {exc})") from None
    return reader


def read_bag_raw(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[RawBagMessage]:
    """Messages of a bag in time order, as the stored CDR bytes. Raises :class:`BagError` on damage."""
    reader = _open_reader(path)
    try:
        wanted = None if topics is None else {_abs(t) for t in topics}
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if wanted is not None:
            missing = wanted - {c.topic for c in reader.connections}
            if missing:
                raise BagError(f"bag {path} has no topic {', '.join(sorted(missing))} "
                               f"(has: {', '.join(sorted({c.topic for c in reader.connections}))})")
        it = reader.messages(connections=conns) if conns else iter(())
        while True:
            try:
                conn, t_ns, data = next(it)
            except StopIteration:
                return
            except Exception as exc:
                raise BagError(f"bag {path} is damaged: {type(exc).__name__}: {exc}") from None
            yield RawBagMessage(conn.topic, conn.msgtype, t_ns, bytes(data))
    finally:
        reader.close()


def read_bag(path: str | Path, topics: Iterable[str] | None = None,
             typestore: Any | None = None) -> Iterator[BagMessage]:
    """``(topic, t_ns, msg)`` in time order, messages deserialized by rosbags (exo_msgs registered)."""
    ts = typestore if typestore is not None else make_typestore()
    reader = _open_reader(path)
    try:
        register_bag_types(ts, reader.connections)
    finally:
        reader.close()
    for m in read_bag_raw(path, topics):
        try:
            msg = ts.deserialize_cdr(m.data, m.msgtype)
        except Exception as exc:
            raise BagError(f"bag {path}, topic '{m.topic}' at t={m.t_ns} ns: cannot deserialize {m.msgtype}: "
                           f"{exc}") from None
        yield BagMessage(m.topic, m.t_ns, msg)


@dataclass(frozen=True, slots=True)
class TopicInfo:
    topic: str
    msgtype: str
    count: int
    qos: tuple[Qos, ...]


@dataclass(frozen=True, slots=True)
class BagSummary:
    path: Path
    storage: str
    files: tuple[str, ...]
    start_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]

    def format(self) -> str:
        lines = [f"Bag:       {self.path}", f"Storage:   {self.storage} ({', '.join(self.files)})",
                 f"Duration:  {self.duration_ns / 1e9:.3f} s",
                 f"Start:     {time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(self.start_ns / 1e9))} "
                 f"({self.start_ns} ns)" if self.message_count else "Start:     -",
                 f"Messages:  {self.message_count}", "Topics:"]
        width = max([len(t.topic) for t in self.topics], default=0)
        for t in self.topics:
            rel = t.qos[0].reliability.name.lower() if t.qos else "?"
            lines.append(f"  {t.topic:<{width}}  {t.count:>8}  {t.msgtype}  [{rel}]")
        return "\n".join(lines)


def bag_summary(path: str | Path) -> BagSummary:
    reader = _open_reader(path)
    try:
        topics = tuple(TopicInfo(c.topic, c.msgtype, c.msgcount, tuple(getattr(c.ext, "offered_qos_profiles", ())))
                       for c in reader.connections)
        files = tuple(f["path"] for f in getattr(reader.storage, "files", [])) or (Path(path).name,)
        storage = "mcap" if all(f.endswith(".mcap") for f in files) else "sqlite3"
        return BagSummary(Path(path), storage, files, reader.start_time if reader.message_count else 0,
                          reader.duration if reader.message_count else 0, reader.message_count, topics)
    except Exception as exc:
        raise BagError(f"bag {path}: cannot read its index: {exc}") from None
    finally:
        reader.close()


# --------------------------------------------------------------------------------------------------------------
# recovery
@dataclass
class RecoveryReport:
    bag: Path
    source: Path
    messages: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)
    truncated_at: int | None = None
    reason: str = ""
    backup: Path | None = None

    def format(self) -> str:
        lines = [f"Recovered {self.messages} message(s) from {self.source} into {self.bag}"]
        for t, n in sorted(self.per_topic.items()):
            lines.append(f"  {t}: {n}")
        if self.truncated_at is not None:
            lines.append(f"Intact data ends at byte {self.truncated_at}: {self.reason}")
        if self.backup is not None:
            lines.append(f"Original kept as {self.backup}")
        return "\n".join(lines)


def _abs(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def recover_bag(path: str | Path, output: str | Path | None = None) -> RecoveryReport:
    """Rebuild a readable bag (complete .mcap + metadata.yaml) from a truncated .mcap, e.g. after a SIGKILL.

    The mcap library's stream reader goes through the intact records; what follows the first damaged or missing
    byte (at most the chunk being written when the recorder died) is dropped. Without ``output`` the bag is
    repaired in place and the original .mcap is kept as ``<name>.mcap.truncated``.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from rosbags.rosbag2.metadata import parse_qos

    from .launch_file import default_share_finder

    path = Path(path)
    mcaps = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if not mcaps or not mcaps[0].is_file():
        raise BagError(f"no .mcap file in {path}")
    if len(mcaps) > 1:
        raise BagError(f"{path} has several .mcap files ({', '.join(m.name for m in mcaps)}): recover one at a time")
    src = mcaps[0]
    bag_dir = src.parent
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[tuple[int, int, bytes]] = []
    report = RecoveryReport(bag=Path(output) if output else bag_dir, source=src)
    with src.open("rb") as f:
        reader = StreamReader(f, validate_crcs=True, record_size_limit=1 << 30)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append((rec.channel_id, rec.log_time, bytes(rec.data)))
        except (McapError, Exception) as exc:  # noqa: B014 - any damage ends the intact part
            report.truncated_at = f.tell()
            report.reason = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    if not channels:
        raise BagError(f"{src}: no intact channel record: nothing to recover")
    try:
        ts = make_typestore(("exo_msgs",), default_share_finder)
    except UnknownTypeError:  # exo_msgs not installed: the schemas stored in the file are enough
        ts = get_typestore(Stores.ROS2_JAZZY)
    for sc in schemas.values():
        if sc.name not in ts.fielddefs:
            ts.register(get_types_from_msg(sc.data.decode("utf-8"), sc.name))
    if output and Path(output).exists():
        raise BagError(f"output {output} exists already: not overwriting")
    tmp_root = Path(output).resolve().parent if output else bag_dir.resolve().parent
    tmp_dir = tmp_root / f".{bag_dir.name}.recover"
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    tmp_dir.mkdir(parents=True)
    target = tmp_dir / (Path(output).name if output else bag_dir.name)
    writer = Writer(target, version=9, storage_plugin=StoragePlugin.MCAP)
    conns = {}
    try:
        writer.open()
        for cid, ch in sorted(channels.items()):
            sc = schemas.get(ch.schema_id)
            if sc is None:
                raise BagError(f"{src}: channel '{ch.topic}' has no schema record")
            qos = parse_qos(ch.metadata.get("offered_qos_profiles", "")) if ch.metadata else []
            conns[cid] = writer.add_connection(ch.topic, sc.name, typestore=ts, offered_qos_profiles=qos)
            report.per_topic[ch.topic] = 0
        for cid, t_ns, data in messages:
            if cid in conns:
                writer.write(conns[cid], t_ns, data)
                report.per_topic[channels[cid].topic] += 1
                report.messages += 1
        writer.close()
    except BaseException:
        writer.abort()
        shutil.rmtree(tmp_dir, ignore_errors=True)
        raise
    if output:
        target.rename(Path(output))
    else:
        backup = src.with_name(src.name + ".truncated")
        n = 1
        while backup.exists():
            n += 1
            backup = src.with_name(f"{src.name}.truncated{n}")
        src.rename(backup)
        report.backup = backup
        new_mcap = target / f"{target.name}.mcap"
        new_mcap.rename(bag_dir / f"{bag_dir.name}.mcap")
        meta = (target / "metadata.yaml").read_text(encoding="utf-8")
        (bag_dir / "metadata.yaml").write_text(meta, encoding="utf-8")
    shutil.rmtree(tmp_dir, ignore_errors=True)
    return report
