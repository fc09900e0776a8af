"""pytest's importlib mode registers this folder's parent as a namespace package "exo_control" that hides the
real one (the root conftest.py puts the sources on sys.path): drop the stand-in and import the real package before
the tests are collected."""

import importlib
import sys

if getattr(sys.modules.get("exo_control"), "__file__", None) is None:
    sys.modules.pop("exo_control", None)
    importlib.import_module("exo_control")
