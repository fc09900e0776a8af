"""simplified_node: the "simplified" baseline controller (App. A) as a thin rclpy node.

    ros2 run exo_control simplified_node --ros-args --params-file $(exo_config)/params/simplified.yaml

Run the estimator in simplified mode with it (per-leg estimate (20)). Topics, timing and the bad-input policy:
exo_control.nodes.torque_cmd_node.
"""

from __future__ import annotations

from typing import Any

from exo_common.node_util import ParameterError, run_node

from exo_control.core.simplified import SimplifiedController, SimplifiedParams
from exo_control.nodes.torque_cmd_node import ControllerNode, build_model, declare_dataclass
from exo_control.nodes.wecc_node import DESCRIPTIONS as WECC_DESCRIPTIONS

DESCRIPTIONS = dict(WECC_DESCRIPTIONS)
DESCRIPTIONS.update({
    "tau_max": "[Nm] actuator saturation of the command (the law itself has no limits)",
    "qd_max": "[rad/s] only reported (ticks asking for more), not enforced",
    "rotor_inertia": "[kg m^2] apparent rotor inertia in the forward model (§10 item 25)",
    "fallback_decay_time": "[s] time constant of the hold-and-decay in flight",
})


class SimplifiedNode(ControllerNode):
    controller_name = "simplified"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("simplified_node", **kwargs)

    def make_core(self) -> SimplifiedController:
        values = declare_dataclass(self, SimplifiedParams, DESCRIPTIONS)
        try:
            params = SimplifiedParams.from_dict(values)
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc
        return SimplifiedController(build_model(self), params)


def main(args: list[str] | None = None) -> int:
    return run_node(SimplifiedNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
