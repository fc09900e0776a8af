"""The "no-drive" condition (spec/wecc.md §5.2): a passive exoskeleton, zero motor torque whatever the inputs.

In the simulator the condition also removes rotor inertia and friction (the plant's job, G = 0, no friction);
this controller only guarantees the zero command with the same interface as the others.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from exo_control.core.torque_cmd import STATUS_OK, TorqueCommand


class NoDriveController:
    """``update(...) -> TorqueCommand`` of zero torque; ``model`` and ``params`` are accepted and unused."""

    name = "no_drive"

    def __init__(self, model: Any = None, params: Any = None) -> None:
        self.model = model
        self.params = params

    def reset(self) -> None:
        """Nothing to forget."""

    def update(self, sample: Any = None, gait: Any = None, tau_int: Any = None,
               tau_int_desired: Any = None) -> TorqueCommand:
        return TorqueCommand(np.zeros(4), STATUS_OK)
