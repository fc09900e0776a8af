"""Repository-wide pytest set-up: unit tests import the packages' sources (so an edit is tested without a
rebuild); system tests start the installed executables, which ``make test`` rebuilds first."""

import importlib
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
PACKAGES = ("exo_estimation", "exo_control", "exo_fes", "exo_hw_can", "exo_sim", "exo_tools")
for pkg in ("exo_estimation", "exo_control", "exo_fes", "exo_hw_can", "exo_sim", "ros_ws/src/exo_tools"):
    sys.path.insert(0, str(ROOT / pkg))
sys.path.insert(0, str(ROOT / "exo_msgs"))  # exo_common from source; exo_msgs.msg comes from the install
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("EXO_ROOT", str(ROOT))

# pytest's importlib mode would register each top-level folder (e.g. ./exo_control, which holds the package
# exo_control/exo_control) as an empty namespace package hiding the real one: import the real ones first.
for pkg in PACKAGES:
    if getattr(sys.modules.get(pkg), "__file__", None) is None:
        sys.modules.pop(pkg, None)
        importlib.import_module(pkg)
