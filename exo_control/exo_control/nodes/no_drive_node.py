"""no_drive_node: the no-drive condition, zero torque on every joint_states sample (spec/wecc.md §5.2).

    ros2 run exo_control no_drive_node

It publishes the same command type on the same topic as the other controllers so a remap swaps them.
"""

from __future__ import annotations

from typing import Any

from exo_common.node_util import run_node

from exo_control.core.no_drive import NoDriveController
from exo_control.nodes.torque_cmd_node import ControllerNode


class NoDriveNode(ControllerNode):
    controller_name = "no_drive"
    needs_estimate = False

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("no_drive_node", **kwargs)

    def make_core(self) -> NoDriveController:
        return NoDriveController()


def main(args: list[str] | None = None) -> int:
    return run_node(NoDriveNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
