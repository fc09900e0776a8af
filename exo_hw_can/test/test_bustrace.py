"""The fault -> safe state measure on a hand-made frame sequence (no bus, no threads): SYNC frames counted from
the reference to the first all-zero command frames of every drive."""

from exo_hw_can.core import bustrace
from exo_hw_can.core.bustrace import Frame


def _torque(data: bytes) -> int:
    return int.from_bytes(data[0:2], "little", signed=True)


def _cmd(t, node, torque):
    return Frame(t, 0x200 + node, int(torque).to_bytes(2, "little", signed=True) + b"\x0f\x00")


def _cycle(t, nodes, torque=100):
    """SYNC, the TPDOs of ``nodes``, then the command frames of nodes 1 and 2."""
    out = [Frame(t, 0x080, b"")]
    out += [Frame(t + 1e-4 * (i + 1), 0x180 + n, bytes(8)) for i, n in enumerate(nodes)]
    out += [_cmd(t + 1e-3, 1, torque), _cmd(t + 1.1e-3, 2, torque)]
    return out


def test_silence_counts_from_the_first_unanswered_sync():
    # node 2 answers SYNCs 0 and 1, then falls silent; the zero commands go out after SYNCs 2 and 3
    frames = _cycle(0.000, [1, 2]) + _cycle(0.002, [1, 2]) + _cycle(0.004, [1]) + _cycle(0.006, [1])
    frames += [Frame(0.0079, 0x201, b"\x00\x00\x02\x00"), Frame(0.00795, 0x202, b"\x00\x00\x02\x00")]
    ref = bustrace.silence_reference(frames, [0x182])
    assert frames[ref].cob_id == 0x080 and frames[ref].t == 0.004
    m = bustrace.periods_to_safe(frames, ref, [0x201, 0x202], _torque)
    assert m.periods == 2 and abs(m.seconds - 0.00395) < 1e-9
    # one zero frame is not the safe state: every drive must have had one
    assert bustrace.periods_to_safe(frames[:-1], ref, [0x201, 0x202], _torque) is None


def test_frame_and_time_references():
    frames = _cycle(0.000, [1, 2]) + [Frame(0.0015, 0x081, b"\x10\x23\x01\x00\x00\x00\x00\x00")]
    frames += _cycle(0.002, [1, 2]) + [_cmd(0.0025, 1, 0), _cmd(0.0026, 2, 0)]
    ref = bustrace.emcy_reference(frames, 1)
    assert frames[ref].cob_id == 0x081
    assert bustrace.periods_to_safe(frames, ref, [0x201, 0x202], _torque).periods == 1
    # a time reference after SYNC 1: no SYNC between it and the zero frames
    m = bustrace.periods_to_safe(frames, 0.0021, [0x201, 0x202], _torque)
    assert m.periods == 0 and abs(m.t_reference - 0.0021) < 1e-12
    # heartbeat: last heartbeat + timeout
    hb = [Frame(0.01, 0x701, b"\x05"), Frame(0.06, 0x701, b"\x05")]
    assert bustrace.heartbeat_loss_reference(hb, 1, 0.15) == 0.06 + 0.15
    assert bustrace.heartbeat_loss_reference(hb, 2, 0.15) is None


def test_statusword_reference_reads_the_fault_bit():
    ok = Frame(0.001, 0x182, bytes(4) + (0x0237).to_bytes(2, "little") + bytes(2))
    bad = Frame(0.003, 0x182, bytes(4) + (0x0218).to_bytes(2, "little") + bytes(2))
    frames = [ok, Frame(0.002, 0x080, b""), bad]
    assert bustrace.statusword_fault_reference(frames, 0x182, 4) == 2
    assert bustrace.statusword_fault_reference(frames[:2], 0x182, 4) is None
