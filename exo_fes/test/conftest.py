"""pytest's importlib mode registers this folder's parent as a namespace package "exo_fes" (and the sibling
"exo_sim") that hides the real one: drop the stand-ins and import the real packages before collection."""

import importlib
import sys

for _name in ("exo_fes", "exo_sim"):
    if getattr(sys.modules.get(_name), "__file__", None) is None:
        sys.modules.pop(_name, None)
        importlib.import_module(_name)
