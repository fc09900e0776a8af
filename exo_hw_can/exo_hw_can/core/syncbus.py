"""A python-can virtual bus connection that answers in the sender's call (no rclpy): the deterministic half of the
emulated drive network.

python-can's ``virtual`` interface joins the connections of one channel through a list of receive queues: ``send``
puts a copy of the frame, stamped with the sender's ``time.time()``, into every other connection's queue, and each
receiver reads its queue from its own thread (for canopen, a ``can.Notifier``). An emulated drive read that way
answers a SYNC whenever the scheduler and the GIL let its thread run, sometimes two cycles late.

``SynchronousVirtualBus`` takes the place of its receive queue in the channel's list with an endpoint whose ``put``
hands the frame to the connection's listeners at once, in the sending thread's ``send`` call. So the drives' TPDOs
are on the bus (in every other connection's queue, stamped after the SYNC) before the SYNC producer's ``send``
returns, exactly as real drives answer within the cycle. Frames are still real python-can frames: the bridge on its
ordinary virtual connection reads and parses them as it would on SocketCAN.

Rules:
  * bus order: every connection must see a frame before it sees the answers to it. python-can delivers in the
    order of the channel's list, so the channel is created by the first SynchronousVirtualBus on it with a list
    that keeps the synchronous connections at its end (plain queues, then forwarding connections, then the
    replying one): create it before the channel's other connections, or it refuses;
  * a frame sent on this connection keeps a non-zero ``timestamp`` its sender set (the emulated drives stamp all
    TPDOs of one SYNC with the instant they sampled, as a drive latches at SYNC), else it is stamped with
    ``time.time()`` as python-can's virtual bus does;
  * deliveries to one connection are serialized (a lock), as a receive thread would serialize them;
  * a listener that raises does not reach the sender: the error is logged and counted in ``errors`` (the sender,
    e.g. the bridge, then simply sees no answer, which is what a faulty drive looks like);
  * at most one *replying* connection (its listeners send frames on the same channel) per channel: two of them,
    fed from two threads, would take each other's delivery lock in opposite orders. Connections whose listeners
    only forward off the channel (the TCP relay) are not replying.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from copy import deepcopy
from typing import Callable

import can
from can.interfaces import virtual

logger = logging.getLogger(__name__)

FrameHandler = Callable[[can.Message], None]


class _OrderedChannel(list):
    """python-can's per-channel list of receivers, kept in delivery order: plain receive queues first, then
    forwarding synchronous connections, then the replying one (which answers in the sender's call)."""

    @staticmethod
    def rank(q) -> int:
        return 0 if not isinstance(q, _DirectEndpoint) else (2 if q.bus.replying else 1)

    def append(self, q) -> None:
        r = self.rank(q)
        i = len(self)
        while i > 0 and self.rank(self[i - 1]) > r:
            i -= 1
        self.insert(i, q)


class _DirectEndpoint:
    """Stands where a receive queue stands in python-can's virtual channel list; ``put`` delivers at once."""

    def __init__(self, bus: "SynchronousVirtualBus") -> None:
        self.bus = bus

    def put(self, msg: can.Message, block: bool = True, timeout: float | None = None) -> None:
        self.bus._deliver(msg)


class SynchronousVirtualBus(virtual.VirtualBus):
    """A connection to a python-can virtual channel whose received frames are handled in the sender's call.

    ``handlers`` are plain callables ``f(msg)``; ``add_listener`` also takes python-can ``Listener`` objects (e.g.
    canopen's ``MessageListener``), called through ``on_message_received``. ``recv`` is not available (there is no
    queue): frames are only delivered to the handlers."""

    def __init__(self, channel, handlers: tuple[FrameHandler, ...] = (), replying: bool = True, **kwargs) -> None:
        self.replying = replying
        self.errors = 0
        self.delivered = 0
        self._handlers: list[FrameHandler] = list(handlers)
        self._deliver_lock = threading.RLock()
        with virtual.channels_lock:
            existing = virtual.channels.get(channel)
            if existing is None:
                virtual.channels[channel] = _OrderedChannel()
            elif not isinstance(existing, _OrderedChannel):
                raise ValueError(f"virtual channel {channel!r} was opened by a plain virtual bus: create the "
                                 "SynchronousVirtualBus first, so that every connection sees a frame before its "
                                 "answers")
            elif replying and any(isinstance(q, _DirectEndpoint) and q.bus.replying for q in existing):
                raise ValueError(f"virtual channel {channel!r} already has a replying synchronous connection: "
                                 "two of them could deadlock (see exo_hw_can.core.syncbus)")
            super().__init__(channel=channel, **kwargs)
            self.channel.remove(self.queue)
            self.queue = _DirectEndpoint(self)            # VirtualBus.send skips its own endpoint by identity
            self.channel.append(self.queue)

    def add_handler(self, handler: FrameHandler) -> None:
        with self._deliver_lock:
            self._handlers.append(handler)

    def add_listener(self, listener: can.Listener) -> None:
        self.add_handler(listener.on_message_received)

    def remove_handlers(self) -> None:
        with self._deliver_lock:
            self._handlers.clear()

    def _deliver(self, msg: can.Message) -> None:
        with self._deliver_lock:
            self.delivered += 1
            for h in self._handlers:
                try:
                    h(msg)
                except Exception:   # noqa: BLE001 - a receiver's bug must not reach the sending node
                    self.errors += 1
                    logger.exception("synchronous virtual bus %r: handler failed on frame 0x%03X",
                                     self.channel_id, msg.arbitration_id)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """python-can's virtual send, except that a timestamp the sender set is kept (see the module rules)."""
        self._check_if_open()
        timestamp = msg.timestamp or time.time()
        all_sent = True
        for bus_queue in self.channel:
            if bus_queue is self.queue:
                continue
            msg_copy = deepcopy(msg)
            msg_copy.timestamp = timestamp
            msg_copy.channel = self.channel_id
            msg_copy.is_rx = True
            try:
                bus_queue.put(msg_copy, block=True, timeout=timeout)
            except queue.Full:
                all_sent = False
        if not all_sent:
            raise can.CanOperationError("Could not send message to one or more recipients")

    def _recv_internal(self, timeout: float | None):
        raise can.CanOperationError("SynchronousVirtualBus has no receive queue: frames go to its handlers")

    def shutdown(self) -> None:
        self.remove_handlers()
        super().shutdown()
