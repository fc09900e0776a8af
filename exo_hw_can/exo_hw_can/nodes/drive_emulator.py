"""drive_emulator: the emulated drive network as its own process, reachable over a loopback TCP relay.

Four CiA 402 drive emulators and the sensor hub (canopen LocalNodes, exo_hw_can.core.emulator) on an in-process
virtual bus, joined to a TCP relay on 127.0.0.1:``port`` (exo_hw_can.core.relay). Both ends are synchronous
connections (exo_hw_can.core.syncbus): the relay's client thread hands each SYNC to the drives, which answer in
that call, and the answers go back to the socket in one write, with no thread or queue in between. The bridge
connects with
python-can ``interface:=serial channel:=socket://127.0.0.1:PORT`` and runs as its own process, as on hardware.
Joint motion from exo_sim's ExoSim when available (plant:=auto), else a per-joint inertia + friction model.
Faults for tests and demos on the topic ``~/inject`` (std_msgs/String): "fault <joint> [code]", "fault_no_emcy
<joint> [code]", "clear <joint>", "silence <joint>|hub", "restore <joint>|hub", "mute_heartbeat <joint>",
"bus warning|passive|bus_off|active".
"""

from __future__ import annotations

import sys
import uuid

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from exo_common.joints import JOINT_NAMES
from exo_common.node_util import COMMAND_QOS, ParameterError, declare, run_node
from rclpy.node import Node
from std_msgs.msg import String

from exo_hw_can.core.emulator import DriveNetworkEmulator
from exo_hw_can.core.plant import make_plant
from exo_hw_can.core.relay import SerialFrameRelay
from exo_hw_can.core.syncbus import SynchronousVirtualBus
from exo_hw_can.core.units import JointUnits
from exo_hw_can.nodes.can_bridge_node import _eds_default


class DriveEmulatorNode(Node):
    def __init__(self) -> None:
        super().__init__("drive_emulator")
        port = declare(self, "port", 29536, "TCP port of the CAN relay on 127.0.0.1 (0 = any free port)",
                       lo=0, hi=65535, read_only=True)
        rate = declare(self, "rate", 333.33, "nominal SYNC rate [Hz] (the plant's step)", lo=1.0, hi=2000.0,
                       read_only=True)
        node_ids = list(declare(self, "node_ids", [1, 2, 3, 4], "node id of the drive of each joint (joint order)",
                                read_only=True))
        hub_id = declare(self, "hub_node_id", 10, "sensor hub node id (0 = none)", lo=0, hi=127, read_only=True)
        plant = declare(self, "plant", "auto", "auto (ExoSim if available), simple, exo_sim", read_only=True,
                        choices=("auto", "simple", "exo_sim"))
        drive_eds = declare(self, "drive_eds", "", "drive EDS ('' = exo_config/eds/exo_drive.eds)", read_only=True)
        hub_eds = declare(self, "hub_eds", "", "hub EDS ('' = exo_config/eds/exo_sensor_hub.eds)", read_only=True)
        cpr = float(declare(self, "counts_per_rev", 8192.0, "encoder counts per motor revolution", lo=1.0, hi=1e9))
        gear = float(declare(self, "gear_ratio", 122.5, "reduction", lo=1.0, hi=1e4))
        vu = float(declare(self, "velocity_unit", 0.1, "counts/s per 0x606C unit", lo=1e-6, hi=1e6))
        rated = float(declare(self, "rated_torque", 0.289, "0x6076 [Nm] motor side", lo=1e-6, hi=100.0))
        gs = float(declare(self, "gauge_scale", 0.01, "0x2100 link Nm per unit", lo=1e-9, hi=100.0))
        if len(node_ids) != 4 or len(set(node_ids)) != 4 or not all(1 <= i <= 127 for i in node_ids):
            raise ParameterError(f"parameter 'node_ids' = {node_ids}: four distinct ids in 1..127")
        units = JointUnits(cpr, gear, vu, rated, gs)
        channel = f"emu-{uuid.uuid4().hex[:8]}"
        self.vbus = SynchronousVirtualBus(channel)                       # the emulated nodes (answer at once)
        self.gateway = SynchronousVirtualBus(channel, replying=False)    # the relay's end (forwards to TCP)
        try:
            self.plant = make_plant(plant, 1.0 / rate, log=lambda s: self.get_logger().info(s))
        except RuntimeError as exc:
            raise ParameterError(str(exc)) from exc
        self.emu = DriveNetworkEmulator(self.vbus, [(i, int(node_ids[i]), units) for i in range(4)],
                                        drive_eds or _eds_default("exo_drive.eds"), self.plant, rate=rate,
                                        hub_node_id=int(hub_id), hub_eds=hub_eds or _eds_default("exo_sensor_hub.eds"),
                                        deferred_plant=True)
        self.emu.start()
        try:
            self.relay = SerialFrameRelay(int(port), self.gateway, after_chunk=self.emu.step_pending).start()
        except OSError as exc:
            raise ParameterError(f"cannot listen on 127.0.0.1:{port}: {exc}") from exc
        self.create_subscription(String, "~/inject", self._on_inject, COMMAND_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", COMMAND_QOS)
        self.create_timer(1.0, self._diag)
        self.get_logger().info(f"drive emulator: nodes {node_ids} + hub {hub_id}, CAN relay listening on "
                               f"127.0.0.1:{self.relay.port} (bridge: interface:=serial "
                               f"channel:=socket://127.0.0.1:{self.relay.port})")
        print(f"relay listening on 127.0.0.1:{self.relay.port}", flush=True)

    def _on_inject(self, msg: String) -> None:
        words = msg.data.split()
        try:
            what = words[0]
            arg = words[1] if len(words) > 1 else ""
            joint = JOINT_NAMES.index(arg) if arg in JOINT_NAMES else None
            code = int(words[2], 0) if len(words) > 2 else 0x2310
            if what == "fault":
                self.emu.inject_fault(joint, code, emcy=True)
            elif what == "fault_no_emcy":
                self.emu.inject_fault(joint, code, emcy=False)
            elif what == "clear":
                self.emu.clear_fault(joint)
            elif what == "silence":
                self.emu.silence(joint, hub=arg == "hub")
            elif what == "restore":
                self.emu.restore(joint, hub=arg == "hub")
            elif what == "mute_heartbeat":
                self.emu.mute_heartbeat(joint)
            elif what == "bus":
                self.emu.inject_bus_error(arg)
            else:
                raise ValueError(f"unknown command '{what}'")
        except (IndexError, ValueError, KeyError, TypeError) as exc:
            self.get_logger().error(f"~/inject '{msg.data}' rejected: {exc}")
            return
        self.get_logger().warning(f"injected: {msg.data}")

    def _diag(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        st = DiagnosticStatus(name="drive_emulator", hardware_id="emulated-can", level=DiagnosticStatus.OK,
                              message=f"{self.relay.clients} client(s), {self.emu.syncs} SYNCs, "
                                      f"{self.emu.dropped_steps} plant steps merged (plant slower than real time)")
        st.values = [KeyValue(key=f"{JOINT_NAMES[d.joint_index]} (node {d.node_id})", value=d.sm.state.name)
                     for d in self.emu.drives]
        arr.status.append(st)
        self.pub_diag.publish(arr)

    def close(self) -> None:
        self.relay.stop()
        self.emu.stop()
        self.gateway.shutdown()
        self.vbus.shutdown()


def main(args=None) -> int:
    sys.setswitchinterval(0.0005)
    return run_node(DriveEmulatorNode, args)


if __name__ == "__main__":
    sys.exit(main())
