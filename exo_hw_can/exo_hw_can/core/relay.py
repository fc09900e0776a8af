"""Loopback TCP relay for a CAN bus across processes (no rclpy; ENV.md "CAN": no SocketCAN in this kernel, and
never a multicast interface). Each client is a python-can ``serial`` bus with
``channel='socket://127.0.0.1:PORT'`` (pyserial);
the relay speaks python-can's serial framing (0xAA, timestamp u32, dlc, id u32 with EFF/RTR/ERR flags, data,
0xBB), forwards every complete frame from one client to all other clients and to an optional local python-can
bus (the emulated drive network), and frames from that bus to all clients: a shared CAN segment on 127.0.0.1.

Bus timestamps: python-can's serial class reads the framing's u32 timestamp field as milliseconds and this relay
leaves it 0 for such clients (the receiver stamps with its own clock). A client that opens its connection with
``TIMESTAMP_HELLO`` (``FastSocketSerialBus``, the bridge's ``serial_fast``) gets every frame stamped with the time
it was put on the bus (the emulator's send, or the relay's receipt of another client's frame), ``time.time()`` in
10 µs units modulo 2**32 (wraps every 11.9 h; the receiver unwraps it against its own clock, the same clock on
127.0.0.1). So the bridge can tell an answer read late from one sent late, as on SocketCAN.

With a forwarding ``SynchronousVirtualBus`` as the local bus (what the drive_emulator node uses) there is no thread
between the socket and the emulated drives: the client's receive thread hands a SYNC to the drives, which answer in
that same call, and their answers leave in one write to the socket right after the chunk that carried the SYNC.
"""

from __future__ import annotations

import logging
import socket
import struct
import threading
import time

import can

from .syncbus import SynchronousVirtualBus

logger = logging.getLogger(__name__)

CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
START, END = 0xAA, 0xBB
#: sent first by a client that wants bus timestamps (plain ASCII: the frame parser would skip it as garbage)
TIMESTAMP_HELLO = b"EXO-CAN-RELAY timestamps 10us\n"
STAMP_UNITS = 1e5                       # timestamp field units per second (10 us)
_WRAP = 1 << 32


def stamp_field(t: float) -> int:
    """``time.time()`` as the relay's timestamp field (10 µs units modulo 2**32)."""
    return int(round(t * STAMP_UNITS)) % _WRAP


def unwrap_stamp(field: int, now: float) -> float:
    """The time a ``stamp_field`` stands for, the one nearest to ``now`` (same clock, within +-5.9 h)."""
    now_units = int(round(now * STAMP_UNITS))
    back = (now_units - field) % _WRAP
    if back >= _WRAP // 2:                # a stamp a little ahead of our clock (rounding)
        back -= _WRAP
    return (now_units - back) / STAMP_UNITS


def restamp(raw: bytes, t: float) -> bytes:
    """An encoded frame with its timestamp field set to ``t``."""
    return raw[:1] + struct.pack("<I", stamp_field(t)) + raw[5:]


def encode(msg: can.Message, stamp: float | None = None) -> bytes:
    """python-can serial framing of one message; timestamp field 0 (receivers use their own clock) unless
    ``stamp`` is given (``stamp_field``: only for clients that asked with TIMESTAMP_HELLO)."""
    arb = msg.arbitration_id & (0x1FFFFFFF if msg.is_extended_id else 0x7FF)
    if msg.is_extended_id:
        arb |= CAN_EFF_FLAG
    if msg.is_error_frame:
        arb |= CAN_ERR_FLAG
    if msg.is_remote_frame:
        arb |= CAN_RTR_FLAG
    data = bytes(msg.data)
    ts = struct.pack("<I", stamp_field(stamp)) if stamp else b"\x00\x00\x00\x00"
    return bytes([START]) + ts + bytes([len(data)]) + struct.pack("<I", arb) + data + bytes([END])


class FrameParser:
    """Incremental parser of the serial framing; resynchronizes on garbage."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.dropped = 0

    def feed(self, chunk: bytes) -> list[bytes]:
        """Complete raw frames (as encoded, start to end byte) found so far."""
        self.buf += chunk
        out = []
        b = self.buf
        while True:
            i = b.find(START)
            if i < 0:
                self.dropped += len(b)
                b.clear()
                break
            if i:
                self.dropped += i
                del b[:i]
            if len(b) < 6:
                break
            dlc = b[5]
            if dlc > 8:
                self.dropped += 1
                del b[:1]
                continue
            n = 11 + dlc
            if len(b) < n:
                break
            if b[n - 1] != END:
                self.dropped += 1
                del b[:1]
                continue
            out.append(bytes(b[:n]))
            del b[:n]
        return out

    @staticmethod
    def decode(raw: bytes) -> can.Message:
        dlc = raw[5]
        arb = struct.unpack_from("<I", raw, 6)[0]
        ext = bool(arb & CAN_EFF_FLAG)
        return can.Message(arbitration_id=arb & (0x1FFFFFFF if ext else 0x7FF), is_extended_id=ext,
                           is_error_frame=bool(arb & CAN_ERR_FLAG), is_remote_frame=bool(arb & CAN_RTR_FLAG),
                           data=raw[10:10 + dlc], dlc=dlc)


class SerialFrameRelay:
    """TCP server on 127.0.0.1 joining python-can serial-over-socket clients (and a local bus) into one bus."""

    def __init__(self, port: int = 0, bus: can.BusABC | None = None, host: str = "127.0.0.1",
                 after_chunk=None) -> None:
        """``after_chunk``: called in the client's thread after the answers to each received chunk have been
        written (the emulator's deferred plant step: ``DriveNetworkEmulator.step_pending``)."""
        if host not in ("127.0.0.1", "localhost", "::1"):
            raise ValueError("the relay only listens on the loopback interface")
        self.bus = bus
        self._srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._srv.bind((host, port))
        self._srv.listen(8)
        self.port = self._srv.getsockname()[1]
        self._clients: list[socket.socket] = []
        self._stamped: set[socket.socket] = set()   # clients that asked for bus timestamps
        self._lock = threading.Lock()
        self._tx_lock = threading.Lock()     # one writer at a time per socket: frames are never interleaved
        self._stop = threading.Event()
        self._local = threading.local()      # per client thread: answers collected during one chunk
        self.frames = 0
        self.after_chunk = after_chunk
        self.after_chunk_errors = 0
        self._threads: list[threading.Thread] = []
        self.direct = isinstance(bus, SynchronousVirtualBus)
        if self.direct and bus.replying:
            raise ValueError("the relay's end of the bus must be a forwarding connection: "
                             "SynchronousVirtualBus(channel, replying=False)")

    def start(self) -> "SerialFrameRelay":
        self._spawn(self._accept, "relay-accept")
        if self.direct:
            self.bus.add_handler(self._on_bus_frame)
        elif self.bus is not None:
            self._spawn(self._from_bus, "relay-bus")
        return self

    def _on_bus_frame(self, msg: can.Message) -> None:
        """A frame of the local bus, in its sender's call: collected when the sender is a client thread handing
        a chunk to the bus (the drives' answers leave together after the chunk), else written at once."""
        plain, stamped = encode(msg), encode(msg, msg.timestamp or time.time())
        batch = getattr(self._local, "batch", None)
        if batch is not None:
            batch.append((plain, stamped))
        else:
            self._broadcast(plain, stamped, None)

    def _spawn(self, fn, name, *args) -> None:
        t = threading.Thread(target=fn, args=args, name=name, daemon=True)
        t.start()
        self._threads.append(t)

    def _accept(self) -> None:
        self._srv.settimeout(0.2)
        while not self._stop.is_set():
            try:
                conn, _ = self._srv.accept()
            except socket.timeout:
                continue
            except OSError:
                break
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._clients.append(conn)
            self._spawn(self._from_client, "relay-client", conn)

    def _broadcast(self, plain: bytes, stamped: bytes, source: socket.socket | None, count: int = 1) -> None:
        """Write frames (encoded without and with bus timestamps) to every client but ``source``."""
        self.frames += count
        with self._lock:
            clients = [(c, c in self._stamped) for c in self._clients if c is not source]
        failed = []
        with self._tx_lock:
            for c, wants_stamps in clients:
                try:
                    c.sendall(stamped if wants_stamps else plain)
                except OSError:
                    failed.append(c)
        for c in failed:
            self._drop(c)

    def _drop(self, conn: socket.socket) -> None:
        with self._lock:
            if conn in self._clients:
                self._clients.remove(conn)
            self._stamped.discard(conn)
        try:
            conn.close()
        except OSError:
            pass

    def _from_client(self, conn: socket.socket) -> None:
        parser = FrameParser()
        conn.settimeout(0.2)
        head: bytes | None = b""          # the connection's first bytes, until we know whether it sent the hello
        while not self._stop.is_set():
            try:
                chunk = conn.recv(4096)
            except socket.timeout:
                continue
            except OSError:
                break
            if not chunk:
                break
            t_rx = time.time()
            if head is not None:
                head += chunk
                if TIMESTAMP_HELLO.startswith(head):
                    continue                                  # (part of) the hello: wait for the rest
                if head.startswith(TIMESTAMP_HELLO):
                    with self._lock:
                        self._stamped.add(conn)
                    chunk = head[len(TIMESTAMP_HELLO):]
                else:
                    chunk = head
                head = None
            self._local.batch = [] if self.direct else None
            try:
                for raw in parser.feed(chunk):
                    self._broadcast(raw, restamp(raw, t_rx), conn)
                    if self.bus is not None:
                        try:
                            self.bus.send(FrameParser.decode(raw))
                        except can.CanError:
                            pass
            finally:
                batch, self._local.batch = self._local.batch, None
            if batch:
                self._broadcast(b"".join(p for p, _ in batch), b"".join(q for _, q in batch), None, len(batch))
            if self.after_chunk is not None:
                try:
                    self.after_chunk()
                except Exception:   # noqa: BLE001 - the relay keeps the bus up; the error is logged and counted
                    self.after_chunk_errors += 1
                    logger.exception("CAN relay: after-chunk callback failed")
        self._drop(conn)

    def _from_bus(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(0.2)
            except can.CanError:
                break
            if msg is not None:
                self._broadcast(encode(msg), encode(msg, msg.timestamp or time.time()), None)

    @property
    def clients(self) -> int:
        with self._lock:
            return len(self._clients)

    def stop(self) -> None:
        self._stop.set()
        try:
            self._srv.close()
        except OSError:
            pass
        with self._lock:
            clients, self._clients = self._clients, []
        for c in clients:
            try:
                c.close()
            except OSError:
                pass
        for t in self._threads:
            t.join(timeout=1.0)


class FastSocketSerialBus(can.BusABC):
    """The same wire format as python-can's serial bus over ``socket://host:port``, but reading the socket in
    chunks (pyserial's socket handler makes two system calls per byte, too slow for ~7000 frames/s).
    Selected with the bridge parameter interface ``serial_fast``; ``serial`` uses python-can's own class."""

    def __init__(self, channel: str, **kwargs) -> None:
        if not channel.startswith("socket://"):
            raise can.CanInitializationError(f"serial_fast needs channel socket://127.0.0.1:PORT, got {channel!r}")
        host, _, port = channel[len("socket://"):].rpartition(":")
        if host not in ("127.0.0.1", "localhost"):
            raise can.CanInitializationError("serial_fast only connects to the loopback relay")
        try:
            self._sock = socket.create_connection((host, int(port)), timeout=2.0)
        except OSError as exc:
            raise can.CanInitializationError(f"cannot connect to the CAN relay at {channel}: {exc}") from exc
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        try:
            self._sock.sendall(TIMESTAMP_HELLO)            # ask the relay for bus timestamps
        except OSError as exc:
            raise can.CanInitializationError(f"cannot talk to the CAN relay at {channel}: {exc}") from exc
        self._parser = FrameParser()
        self._pending: list[bytes] = []
        self._tx = threading.Lock()
        self.channel_info = f"CAN relay {channel}"
        super().__init__(channel=channel, **kwargs)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        try:
            with self._tx:
                self._sock.sendall(encode(msg))
        except OSError as exc:
            raise can.CanOperationError(f"relay send failed: {exc}") from exc

    def _recv_internal(self, timeout: float | None):
        if not self._pending:
            self._sock.settimeout(timeout)
            try:
                chunk = self._sock.recv(4096)
            except socket.timeout:
                return None, False
            except OSError as exc:
                raise can.CanOperationError(f"relay receive failed: {exc}") from exc
            if not chunk:
                raise can.CanOperationError("the CAN relay closed the connection")
            self._pending = self._parser.feed(chunk)
            if not self._pending:
                return None, False
        raw = self._pending.pop(0)
        msg = FrameParser.decode(raw)
        field = struct.unpack_from("<I", raw, 1)[0]
        if field:                                     # the relay's bus timestamp (we sent TIMESTAMP_HELLO)
            msg.timestamp = unwrap_stamp(field, time.time())
        return msg, False

    def shutdown(self) -> None:
        super().shutdown()
        try:
            self._sock.close()
        except OSError:
            pass


#: the buses the bridge opens: the exoskeleton's SocketCAN, the in-process virtual bus, the loopback relay
BUS_INTERFACES: tuple[str, ...] = ("socketcan", "virtual", "serial", "serial_fast")


def make_bus(interface: str, channel: str, bitrate: int, connect_timeout: float = 10.0) -> can.BusABC:
    """The bridge's bus: python-can ``socketcan`` (the exoskeleton), ``virtual`` (in-process), ``serial`` with
    ``socket://127.0.0.1:PORT`` (python-can's serial class to the relay) or ``serial_fast`` (same relay).
    A relay that is not listening yet (started in the same launch) is retried for ``connect_timeout`` s."""
    if interface not in BUS_INTERFACES:
        raise ValueError(f"CAN interface '{interface}' is not supported: use one of {', '.join(BUS_INTERFACES)} "
                         "(traffic must stay on the CAN bus or the loopback interface)")
    if interface in ("serial", "serial_fast") and channel.startswith("socket://"):
        deadline = time.monotonic() + connect_timeout
        while True:
            try:
                if interface == "serial_fast":
                    return FastSocketSerialBus(channel)
                return can.Bus(interface="serial", channel=channel, timeout=0.05)
            except (can.CanError, OSError):   # pyserial's SerialException is an OSError
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
    if interface == "serial_fast":
        return FastSocketSerialBus(channel)
    if interface == "serial":
        return can.Bus(interface="serial", channel=channel, timeout=0.05)
    if interface == "socketcan":
        return can.Bus(interface="socketcan", channel=channel, bitrate=bitrate)
    return can.Bus(interface="virtual", channel=channel, bitrate=bitrate)
