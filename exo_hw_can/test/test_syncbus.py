"""The deterministic emulated network (SynchronousVirtualBus): drives answer a SYNC inside the SYNC producer's send
call, bus order is kept for every other connection, a failing handler never reaches the sender; and the bridge's
receive-path tolerance (heartbeat consumer evidence, a miss whose answer straddled the check)."""

import time
import uuid

import can
import pytest
from exo_hw_can.core.bridge import CanBridge
from exo_hw_can.core.loopback import build_loopback, default_config, default_safety
from exo_hw_can.core.syncbus import SynchronousVirtualBus

SYNC = 0x080


def _drain(bus):
    out = []
    while True:
        m = bus.recv(timeout=0)
        if m is None:
            return out
        out.append(m)


def test_every_sync_is_answered_before_the_producers_send_returns():
    """The bridge's tick is called from this thread; when it returns, a probe's queue (non-blocking read) already
    holds the SYNC followed by both TPDOs of every drive and the hub's, each stamped after the SYNC: the answer is
    on the bus within the cycle at every SYNC, whatever the scheduler does afterwards."""
    lb = build_loopback(default_config(200.0), default_safety(), run=False)
    probe = can.Bus(interface="virtual", channel=lb.buses[0].channel_id)
    try:
        expected = {0x180 + n for n in (1, 2, 3, 4, 10)} | {0x280 + n for n in (1, 2, 3, 4, 10)}
        _drain(probe)
        def tpdo(i):
            return 0x180 < i < 0x200 or 0x280 < i < 0x300
        for _ in range(200):
            lb.bridge.tick()
            frames = [f for f in _drain(probe) if not 0x700 < f.arbitration_id < 0x780]   # heartbeats aside
            syncs = [i for i, f in enumerate(frames) if f.arbitration_id == SYNC]
            assert len(syncs) == 1, [hex(f.arbitration_id) for f in frames]
            s = syncs[0]
            assert {f.arbitration_id for f in frames[s + 1:] if tpdo(f.arbitration_id)} == expected
            assert all(f.timestamp >= frames[s].timestamp for f in frames[s + 1:])
            assert not any(tpdo(f.arbitration_id) for f in frames[:s])    # nothing left over from before
        assert lb.buses[1].errors == 0 and lb.emulator.syncs == 200
    finally:
        probe.shutdown()
        lb.close()


def test_bus_order_handler_errors_and_channel_rules():
    ch = f"sync-{uuid.uuid4().hex[:8]}"
    seen = []

    def answer(msg):
        seen.append(msg.arbitration_id)
        if msg.arbitration_id == 0x080:
            responder.send(can.Message(arbitration_id=0x181, data=b"\x01", is_extended_id=False))
        elif msg.arbitration_id == 0x666:
            raise RuntimeError("emulator bug")

    responder = SynchronousVirtualBus(ch, (answer,))
    forward = []
    forwarder = SynchronousVirtualBus(ch, (lambda m: forward.append(m.arbitration_id),), replying=False)
    master = can.Bus(interface="virtual", channel=ch)
    observer = can.Bus(interface="virtual", channel=ch)       # opened after the responder: still sees SYNC first
    try:
        master.send(can.Message(arbitration_id=0x080, data=b"", is_extended_id=False))
        assert [m.arbitration_id for m in _drain(observer)] == [0x080, 0x181]
        assert [m.arbitration_id for m in _drain(master)] == [0x181]
        assert forward == [0x080, 0x181]                      # the forwarder sees the frame before its answer
        master.send(can.Message(arbitration_id=0x666, data=b"", is_extended_id=False))   # does not raise here
        assert responder.errors == 1 and seen == [0x080, 0x666]
        with pytest.raises(can.CanOperationError, match="no receive queue"):
            responder.recv(0.01)
        with pytest.raises(ValueError, match="already has a replying"):
            SynchronousVirtualBus(ch)
    finally:
        for b in (observer, master, forwarder, responder):
            b.shutdown()
    plain = f"plain-{uuid.uuid4().hex[:8]}"
    first = can.Bus(interface="virtual", channel=plain)
    try:
        with pytest.raises(ValueError, match="create the SynchronousVirtualBus first"):
            SynchronousVirtualBus(plain)
    finally:
        first.shutdown()


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _bridge_without_network(clock):
    """A bridge on a channel of its own, set up as after start-up (operational, drives armed), for feeding frames
    to its receive path by hand."""
    cfg = default_config(200.0, hub=False)
    bus = can.Bus(interface="virtual", channel=f"solo-{uuid.uuid4().hex[:8]}")
    br = CanBridge(bus, cfg, default_safety(), clock=clock, log=lambda s: None)
    br.operational = True
    br.cycle = 1
    br.t_operational = clock()
    for n in br.nodes:
        n.armed = True
        n.last_heartbeat = n.last_frame = clock()
    return br, bus


def _frame(cob, data, stamp):
    return can.Message(arbitration_id=cob, data=data, is_extended_id=False, timestamp=stamp)


def test_heartbeat_loss_needs_a_newer_frame_than_the_deadline():
    """A bridge that was descheduled past the heartbeat timeout has heartbeats waiting in its queue: it must not
    take the node for lost until it has read a frame put on the bus later than the node's heartbeat + timeout."""
    clock = _Clock()
    br, bus = _bridge_without_network(clock)
    try:
        t0 = time.time()
        for n in br.nodes:
            br._on_frame(_frame(0x700 + n.node_id, b"\x05", t0))
        clock.t += 0.3                                          # the bridge wakes 0.3 s later (timeout 0.15 s)
        hb_left = br.nodes[0]
        assert not br._heartbeat_lost(hb_left, clock())        # nothing newer than t0 read yet: only behind
        br._on_frame(_frame(0x700 + 2, b"\x05", t0 + 0.10))     # read from the backlog, still within the timeout
        assert not br._heartbeat_lost(hb_left, clock())
        br._on_frame(_frame(0x700 + 2, b"\x05", t0 + 0.16))     # bus time now past left_hip's deadline: the
        #                                                         receive path trips it at this very frame
        assert br._heartbeat_lost(hb_left, clock())
        assert hb_left.lost and any("left_hip (node 1) lost: no heartbeat" in r for r in br.safety.latched)
        assert not br._heartbeat_lost(br.nodes[1], clock())     # left_knee's heartbeat is recent
        assert not br.nodes[1].lost
        hb_left.heartbeat_stamp = 0.0                            # a bus without timestamps: the clock alone
        assert br._heartbeat_lost(hb_left, clock())
    finally:
        bus.shutdown()


def test_a_miss_is_undone_when_the_rest_of_the_answer_was_on_the_bus_in_time():
    """TPDO1 of a drive read before the check, TPDO2 read after it but stamped before the next SYNC: the drive
    answered in time, so the miss the check counted is undone (the receive path was behind, not the drive)."""
    clock = _Clock()
    br, bus = _bridge_without_network(clock)
    try:
        t_sync = time.time()
        for d in br.drives:                       # every drive answers completely, except right_hip's TPDO2
            for k, layout in enumerate(br.tpdos):
                if d.node_id == 3 and k == 1:
                    continue
                br._on_frame(_frame(layout.cob_id(d.node_id), bytes(layout.size), t_sync + 1e-4))
        right_hip = br.drives[2]
        br._check_responses(clock())
        assert right_hip.missed == 1 and right_hip.miss_counted
        br._t_sync_stamp = t_sync + 5e-3          # the next SYNC
        for d in br.drives:
            d.got = d.late = 0
        br._on_frame(_frame(br.tpdos[1].cob_id(3), bytes(br.tpdos[1].size), t_sync + 2e-4))   # the late half
        assert right_hip.missed == 0 and not right_hip.miss_counted
        assert right_hip.got == 0                 # it answers the previous SYNC, not this one
    finally:
        bus.shutdown()
