"""wecc_node: the WECC virtual-mass QP controller (exo_control.core.wecc) as a thin rclpy node.

    ros2 run exo_control wecc_node --ros-args --params-file $(exo_config)/params/wecc.yaml

Topics, timing and the bad-input policy: exo_control.nodes.torque_cmd_node.
"""

from __future__ import annotations

from typing import Any

from exo_common.node_util import ParameterError, run_node

from exo_control.core.wecc import WeccController, WeccParams
from exo_control.nodes.torque_cmd_node import ControllerNode, build_model, declare_dataclass

DESCRIPTIONS = {
    "dt": "[s] control period Δt of (27) (§10 item 16)",
    "m_virt_single": "Table IV virtual inertia, single stance [backpack, thigh L, shank L, thigh R, shank R] kg m^2",
    "m_virt_double": "Table IV virtual inertia, double stance [kg m^2]",
    "m_virt_blend_time": "[s] first-order blend of M_virt at stance switches (§10 item 9); 0 = discrete (paper)",
    "tau_max": "[Nm] torque limit (25)",
    "p_max": "[W] power limit (26)",
    "qd_max": "[rad/s] velocity limit of (27) (paper's QP value 3.0; hardware peak 3.2)",
    "eps_v": "[rad/s] floor of |qd| in P_max/|qd| (§10 item 13)",
    "eps_tau": "cost weight on tau (§10 item 15)",
    "friction_coulomb": "Table III Coulomb c0 [Nm], joint order LH LK RH RK (paper mapping, §10 item 6)",
    "friction_viscous": "Table III viscous c1 [Nm s/rad], joint order LH LK RH RK",
    "friction_smoothing_velocity": "[rad/s] sign(qd) ~ tanh(qd/v) (§10 item 12)",
    "friction_sign_mode": "tanh, or intent (CORC: below v use the sign of tau_int)",
    "friction_scale": "fraction of the friction model compensated",
    "use_rotor_inertia": "add the apparent rotor inertia to M in the EOM row (24) (§10 item 25)",
    "velocity_slack": "off | fallback (slacken (27) when the QP is infeasible) | always (§10 item 14)",
    "slack_weight": "quadratic penalty on the velocity-row slack",
    "fallback_decay_time": "[s] time constant of the hold-and-decay fallback (QP failure, flight)",
    "osqp_eps_abs": "OSQP absolute tolerance",
    "osqp_eps_rel": "OSQP relative tolerance",
    "osqp_max_iter": "OSQP iteration limit",
    "osqp_polish": "OSQP solution polishing (osqp 1.1.3 prints to stdout when there is nothing to polish)",
    "osqp_time_limit": "[s] OSQP time limit, 0 = none",
}


class WeccNode(ControllerNode):
    controller_name = "wecc"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("wecc_node", **kwargs)

    def make_core(self) -> WeccController:
        values = declare_dataclass(self, WeccParams, DESCRIPTIONS)
        try:
            params = WeccParams.from_dict(values)
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc
        return WeccController(build_model(self), params)


def main(args: list[str] | None = None) -> int:
    return run_node(WeccNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
