"""The loopback TCP relay with synchronous connections at both ends (what drive_emulator runs): the bridge
configures the emulated drives by SDO through it, each SYNC is answered in the relay's receive call, the answers
carry bus timestamps for the client that asked (serial_fast) and none for python-can's own serial class."""

import socket
import struct
import time
import uuid

import can
import pytest
from exo_hw_can.core.bridge import CanBridge
from exo_hw_can.core.emulator import DriveNetworkEmulator
from exo_hw_can.core.loopback import default_config, default_safety
from exo_hw_can.core.plant import JointInertiaPlant
from exo_hw_can.core.relay import (
    FastSocketSerialBus,
    FrameParser,
    SerialFrameRelay,
    encode,
    stamp_field,
    unwrap_stamp,
)
from exo_hw_can.core.syncbus import SynchronousVirtualBus
from exo_hw_can.core.units import JointUnits


def test_stamp_field_unwraps_against_the_receivers_clock():
    now = time.time()
    for dt in (0.0, -1e-5, -0.003, -5.0, 2e-5):
        assert unwrap_stamp(stamp_field(now + dt), now) == pytest.approx(now + dt, abs=1e-5)
    t = 42949.67295 + 0.5                      # just past a wrap of the 10 us field
    assert stamp_field(t) < 100_000 and unwrap_stamp(stamp_field(t), t + 0.01) == pytest.approx(t, abs=1e-5)
    raw = encode(can.Message(arbitration_id=0x181, data=b"\x01\x02", is_extended_id=False), now)
    assert struct.unpack_from("<I", raw, 1)[0] == stamp_field(now)
    assert FrameParser().feed(raw) == [raw]


def _read_for(sock, seconds):
    """Everything the socket delivers within ``seconds`` (heartbeats never let it go quiet)."""
    out = b""
    deadline = time.monotonic() + seconds
    while (left := deadline - time.monotonic()) > 0:
        sock.settimeout(left)
        try:
            chunk = sock.recv(65536)
        except socket.timeout:
            break
        if not chunk:
            break
        out += chunk
    return out


def test_sync_answered_through_the_relay_with_timestamps_for_the_client_that_asked():
    cfg = default_config(200.0)
    ch = f"relay-{uuid.uuid4().hex[:8]}"
    emu_bus = SynchronousVirtualBus(ch)
    gateway = SynchronousVirtualBus(ch, replying=False)
    emu = DriveNetworkEmulator(emu_bus, [(i, i + 1, JointUnits()) for i in range(4)], cfg.drive_eds,
                               JointInertiaPlant(), rate=cfg.rate, hub_node_id=cfg.hub_node_id, hub_eds=cfg.hub_eds,
                               deferred_plant=True).start()
    relay = SerialFrameRelay(0, gateway, after_chunk=emu.step_pending).start()
    plain = socket.create_connection(("127.0.0.1", relay.port), timeout=2.0)   # like python-can's serial class
    bus = FastSocketSerialBus(f"socket://127.0.0.1:{relay.port}")
    stamps = []

    class Stamps(can.Listener):
        def on_message_received(self, msg):
            if 0x180 < msg.arbitration_id < 0x200:
                stamps.append((msg.timestamp, time.time()))

    bridge = CanBridge(bus, cfg, default_safety(), log=lambda s: None)
    bridge.network.listeners.append(Stamps())
    try:
        deadline = time.monotonic() + 2.0
        while relay.clients < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        bridge.start()                                   # NMT + SDO configuration through the relay
        _read_for(plain, 0.1)                            # drop the start-up traffic
        t_before = time.time()
        for _ in range(20):
            bridge.tick()
            time.sleep(1.0 / cfg.rate)
        time.sleep(0.1)
        parser = FrameParser()
        frames = parser.feed(_read_for(plain, 0.2))
        ids = [FrameParser.decode(r).arbitration_id for r in frames]
        assert ids.count(0x080) == 20 and len([i for i in ids if 0x180 < i < 0x200]) >= 20 * 5
        assert all(struct.unpack_from("<I", r, 1)[0] == 0 for r in frames)    # no stamps: it did not ask
        assert emu.syncs == 20 and emu.last_sample is not None and relay.after_chunk_errors == 0
        assert stamps and all(t_before < ts <= rx + 1e-4 for ts, rx in stamps)  # bus time, before it was read
    finally:
        bridge.stop()
        bus.shutdown()
        plain.close()
        relay.stop()
        emu.stop()
        gateway.shutdown()
        emu_bus.shutdown()
